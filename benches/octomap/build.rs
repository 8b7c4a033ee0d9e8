//! Compiles the C++ shim and links Debian's liboctomap (`liboctomap-dev`).
fn main() {
    println!("cargo:rerun-if-changed=src/shim.cpp");
    cc::Build::new()
        .cpp(true)
        .file("src/shim.cpp")
        .flag_if_supported("-std=c++14")
        .opt_level(2)
        .warnings(false)
        .compile("octoshim");
    println!("cargo:rustc-link-lib=octomap");
    println!("cargo:rustc-link-lib=octomath");
}
