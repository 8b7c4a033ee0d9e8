#!/usr/bin/env python3
"""Where the footprint firmware's flash and rig-cycle stack go.

    python3 footprint.py FOOTPRINT.elf BASELINE.elf

FOOTPRINT.elf is a `--features footprint` build, BASELINE.elf the
`--features footprint,baseline` build for the same target (`.ci/firmware`
leaves them as `target/ci/{m4,m0,rv}-fp.elf` and `...-fp-baseline.elf`).
Prints

1. flash by section and the difference (the crate's flash);
2. `.text` by class, in both ELFs and their difference: the crate's code
   inlined into the firmware's functions, by the outermost `cpm` call it was
   inlined from (`update_rig`, `merge`, ...), the crate's out-of-line
   functions, `libm`, compiler-builtins (memory copies, 64-bit and soft-float
   arithmetic), the firmware and its runtime. Every instruction is attributed
   through its DWARF inline chain with `llvm-addr2line -i` (LLVM's, on PATH
   or in $LLVM_ADDR2LINE; without it only the symbol classes are printed);
3. the symbols (llvm-nm -S) that the footprint has and the baseline has not,
   or that differ in size, largest first;
4. the stack frames of the rig cycle (`footprint::one_cycle`, everything of
   `update_rig` inlined into it) and of the functions it calls, read from
   their prologues (Arm `push`/`vpush`/`sub sp`, RISC-V `addi sp, sp, -N`).

Needs llvm-tools (`rustup component add llvm-tools`) for llvm-nm and
llvm-objdump.
"""

import bisect
import collections
import glob
import json
import os
import re
import shutil
import subprocess
import sys


def llvm_tool(name):
    sysroot = subprocess.check_output(["rustc", "--print", "sysroot"], text=True).strip()
    found = glob.glob(os.path.join(sysroot, "lib", "rustlib", "*", "bin", name))
    if found:
        return found[0]
    return shutil.which(name) or sys.exit(f"{name} not found: rustup component add llvm-tools")


NM = llvm_tool("llvm-nm")
OBJDUMP = llvm_tool("llvm-objdump")
ADDR2LINE = os.environ.get("LLVM_ADDR2LINE") or shutil.which("llvm-addr2line")


def unhash(name):
    """A demangled name without its `::h0123...` hash, legacy-mangling
    escapes (`$LT$`, `$C$`, ...) decoded, and generic arguments dropped."""
    name = re.sub(r"::h[0-9a-f]{16}$", "", name)
    for k, v in (("$LT$", "<"), ("$GT$", ">"), ("$C$", ","), ("$u20$", " "), ("$RF$", "&"),
                 ("$BP$", "*"), ("$u7b$", "{"), ("$u7d$", "}"), ("..", "::")):
        name = name.replace(k, v)
    while True:
        shorter = re.sub(r"<[^<>]*>", "", name)
        if shorter == name:
            return name
        name = shorter


def sections(elf):
    out = subprocess.check_output([OBJDUMP, "-h", elf], text=True)
    sizes = {}
    for line in out.splitlines():
        p = line.split()
        if len(p) >= 5 and p[0].isdigit():
            sizes[p[1]] = int(p[2], 16)
    return sizes


FLASH = [".vector_table", ".init.rust", ".text", ".rodata", ".eh_frame", ".data"]


def symbols(elf):
    """(address, size, type, demangled name) of every defined symbol."""
    out = subprocess.check_output([NM, "-S", "-C", "--defined-only", elf], text=True)
    rows = []
    for line in out.splitlines():
        p = line.split(None, 3)
        if len(p) == 4:
            rows.append((int(p[0], 16), int(p[1], 16), p[2], p[3]))
    return rows


def symbol_class(name):
    n = unhash(name)
    if n.startswith("cpm::") or n.startswith("<cpm::"):
        return "cpm, out of line"
    if n.startswith("libm::") or n in ("fminf", "fmaxf", "fmodf", "sqrtf", "sincosf"):
        return "libm"
    if (
        n.startswith("compiler_builtins")
        or n.startswith("__")
        or n in ("memset", "memcpy", "memmove", "memcmp", "abort")
    ):
        return "compiler-builtins"
    return "firmware and runtime"


def text_classes(elf):
    """Bytes of .text by class; cpm code inlined into other functions by the
    outermost cpm function of its inline chain."""
    funcs = sorted(
        (a & ~1, s, n) for a, s, t, n in symbols(elf) if t in "tTwW" and s > 0
    )
    starts = [f[0] for f in funcs]

    def owner(addr):
        i = bisect.bisect_right(starts, addr) - 1
        if i >= 0 and addr < funcs[i][0] + funcs[i][1]:
            return funcs[i][2]
        return "?"

    dis = subprocess.check_output([OBJDUMP, "-d", "--no-show-raw-insn", elf], text=True)
    addrs = [int(m.group(1), 16) for m in re.finditer(r"^\s*([0-9a-f]+):\s", dis, re.M)]
    end = sum(
        int(p[3], 16) + int(p[2], 16)
        for p in (l.split() for l in subprocess.check_output([OBJDUMP, "-h", elf], text=True).splitlines())
        if len(p) >= 5 and p[1] == ".text"
    )
    sizes = [(b - a) for a, b in zip(addrs, addrs[1:] + [end])]
    chains = [None] * len(addrs)
    if ADDR2LINE:
        try:
            res = subprocess.run(
                [ADDR2LINE, "--output-style=JSON", "-f", "-i", "-C", "-e", elf],
                input="\n".join(hex(a) for a in addrs),
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            parsed = [json.loads(l) for l in res.splitlines() if l.strip()]
            if len(parsed) == len(addrs):
                chains = [[unhash(f["FunctionName"]) for f in c["Symbol"]] for c in parsed]
        except (OSError, subprocess.CalledProcessError, ValueError, KeyError) as e:
            print(f"(llvm-addr2line failed: {e}; inlined cpm code counts as firmware)")
    by = collections.Counter()
    for addr, size, chain in zip(addrs, sizes, chains):
        cls = symbol_class(owner(addr))
        if cls == "firmware and runtime" and chain:
            api = [n for n in chain if n.startswith("cpm::") or n.startswith("<cpm::")]
            if api:
                cls = "cpm inlined: " + api[-1]
        by[cls] += size
    return by


def frame(dis_lines):
    """Bytes a function's prologue reserves: pushes, vpushes, sp adjustments
    before the first branch."""
    total = 0
    for line in dis_lines[:24]:
        ins = line.split("\t")[-2:] if "\t" in line else [line]
        text = " ".join(ins)
        m = re.search(r"\b(push(?:\.w)?|stmdb(?:\.w)?\s+sp!,)\s*\{([^}]*)\}", text)
        if m:
            total += 4 * len([r for r in m.group(2).split(",") if r.strip()])
            continue
        m = re.search(r"\bvpush\s*\{([^}]*)\}", text)
        if m:
            regs = [r.strip() for r in m.group(1).split(",")]
            if len(regs) == 1 and "-" in regs[0]:
                a, b = (int(x.strip()[1:]) for x in regs[0].split("-"))
                regs = list(range(a, b + 1))
            total += 8 * len(regs)
            continue
        m = re.search(r"\bsub(?:\.w)?\s+sp,\s*(?:sp,\s*)?#(0x[0-9a-f]+|\d+)", text)
        if m:
            total += int(m.group(1), 0)
            continue
        m = re.search(r"\b(?:c\.)?addi(?:16sp)?\s+sp,\s*(?:sp,\s*)?(-0x[0-9a-f]+|-\d+)", text)
        if m:
            total += -int(m.group(1), 0)
            continue
    return total


def frames(elf, root="footprint::one_cycle"):
    dis = subprocess.check_output([OBJDUMP, "-d", "--no-show-raw-insn", "-C", elf], text=True)
    bodies, name = {}, None
    for line in dis.splitlines():
        m = re.match(r"^[0-9a-f]+ <(.*)>:$", line)
        if m:
            name = unhash(m.group(1))
            bodies.setdefault(name, [])
        elif name and line.strip():
            bodies[name].append(line)
    out = []
    roots = [n for n in bodies if n.endswith(root)]
    for r in roots:
        out.append((r, frame(bodies[r])))
        callees = collections.OrderedDict()
        for line in bodies[r]:
            m = re.search(r"\b(bl|jal|jalr|call|b|b\.w|j|tail)\s.*<([^>+]+)>", line)
            if m and unhash(m.group(2)) != r:
                callees.setdefault(unhash(m.group(2)), m.group(1))
        for c, how in callees.items():
            if c in bodies:
                tail = [
                    unhash(t.group(1))
                    for t in (re.search(r"\b(?:b|b\.w|j|tail)\s.*<([^>+]+)>", l) for l in bodies[c])
                    if t and unhash(t.group(1)) != c
                ]
                note = f" (then branches to {', '.join(dict.fromkeys(tail))})" if tail else ""
                out.append((f"  calls {c}{note}", frame(bodies[c])))
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    fp, base = sys.argv[1], sys.argv[2]
    sf, sb = sections(fp), sections(base)
    print("== flash by section (bytes): footprint, baseline, difference")
    for s in FLASH:
        if sf.get(s, 0) or sb.get(s, 0):
            print(f"{s:14} {sf.get(s, 0):8} {sb.get(s, 0):8} {sf.get(s, 0) - sb.get(s, 0):8}")
    ff, fb = sum(sf.get(s, 0) for s in FLASH), sum(sb.get(s, 0) for s in FLASH)
    print(f"{'flash':14} {ff:8} {fb:8} {ff - fb:8}")

    print("\n== .text by class: footprint, baseline, difference"
          + ("" if ADDR2LINE else " (no llvm-addr2line: inlined cpm code counts as firmware)"))
    cf, cb = text_classes(fp), text_classes(base)
    for k in sorted(set(cf) | set(cb), key=lambda k: -(cf[k] - cb[k])):
        print(f"{cf[k]:8} {cb[k]:8} {cf[k] - cb[k]:8}  {k}")
    print(f"{sum(cf.values()):8} {sum(cb.values()):8} {sum(cf.values()) - sum(cb.values()):8}  total")

    print("\n== symbols new or changed in the footprint (llvm-nm -S): size, change, type, name")
    def by_name(rows):
        c = collections.Counter()
        types = {}
        for _, size, t, n in rows:
            if t.lower() in "trd":
                # Anonymous constants (strings, literals) as one entry.
                key = "anonymous constants (.Lanon.*)" if n.startswith(".Lanon.") else unhash(n)
                c[key] += size
                types[key] = t
        return c, types
    nf, tf = by_name(symbols(fp))
    nb, _ = by_name(symbols(base))
    changed = [(nf[n] - nb.get(n, 0), n) for n in nf if nf[n] != nb.get(n, 0)]
    for d, n in sorted(changed, reverse=True):
        print(f"{nf[n]:8} {d:+8}  {tf[n]}  {n}")
    gone = [n for n in nb if n not in nf and nb[n]]
    for n in gone:
        print(f"{0:8} {-nb[n]:+8}  -  {n} (baseline only)")

    print("\n== stack frames of the rig cycle and its callees (prologues), bytes")
    for name, size in frames(fp):
        print(f"{size:8}  {name}")


if __name__ == "__main__":
    main()
