//! The `serde` feature: the types round-trip, and a Geometry, Clamp or
//! FieldOfView read from data is checked by its constructor.
//! `cargo test -p cpm --features serde --test serde`
#![cfg(feature = "serde")]

use cpm::{Clamp, Error, FieldOfView, Geometry, NoEcho, Pose, RigUpdate};

fn round_trip<T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + core::fmt::Debug>(
    v: T,
) {
    let text = serde_json::to_string(&v).expect("serialises");
    let back: T = serde_json::from_str(&text).expect("deserialises");
    assert_eq!(back, v, "{text}");
}

#[test]
fn values_round_trip() {
    round_trip(Pose::new(1.5, -2.25, 0.3));
    round_trip(Geometry::new(0.1, -3.2, 4.0).unwrap());
    round_trip(Clamp::PAPER);
    round_trip(FieldOfView::POLAROID_6500);
    round_trip(
        FieldOfView::new(10.0, 0.02, 0.05)
            .unwrap()
            .with_no_echo(NoEcho::FreeUpTo(3.0))
            .unwrap(),
    );
    round_trip(Error::CapacityTooSmall {
        needed: 84,
        capacity: 10,
    });
    round_trip(RigUpdate {
        updated: 12,
        off_map: 3,
        no_echo: 1,
        ignored: 0,
        skipped: 2,
    });
}

#[test]
fn invalid_values_are_refused_when_read() {
    let zero_cells = r#"{"cell_size":0.0,"origin_x":0.0,"origin_y":0.0}"#;
    assert!(serde_json::from_str::<Geometry>(zero_cells).is_err());
    let upside_down = r#"{"lower":0.9,"upper":0.1}"#;
    assert!(serde_json::from_str::<Clamp>(upside_down).is_err());
    let mut fov = serde_json::to_value(FieldOfView::POLAROID_6500).unwrap();
    fov["angle"] = serde_json::json!(7.0);
    let err = serde_json::from_value::<FieldOfView>(fov).unwrap_err();
    assert!(err.to_string().contains("angle"), "{err}");
}
