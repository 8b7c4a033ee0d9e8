//! Deserialisation through the constructors (feature `serde`): a
//! [`Geometry`], [`Clamp`] or [`FieldOfView`] read from data is checked
//! exactly as one built in code, so bad numbers are an [`Error`] (as the
//! deserialiser's error), never a value the crate would refuse. Serialised,
//! each is its fields by name (`cell_size`, `origin_x`, `origin_y`;
//! `lower`, `upper`; `max_range`, `angle`, `min_range`, `below_min`,
//! `no_echo`, `no_return_at`). O(1) per value.

use crate::{BelowMinRange, Clamp, Error, FieldOfView, Geometry, NoEcho};

/// A [`Geometry`] as read, before [`Geometry::new`] checks it.
#[derive(serde::Deserialize)]
pub(crate) struct GeometryRaw {
    cell_size: f32,
    origin_x: f32,
    origin_y: f32,
}

impl TryFrom<GeometryRaw> for Geometry {
    type Error = Error;
    fn try_from(r: GeometryRaw) -> Result<Self, Error> {
        Geometry::new(r.cell_size, r.origin_x, r.origin_y)
    }
}

/// A [`Clamp`] as read, before [`Clamp::new`] checks it.
#[derive(serde::Deserialize)]
pub(crate) struct ClampRaw {
    lower: f32,
    upper: f32,
}

impl TryFrom<ClampRaw> for Clamp {
    type Error = Error;
    fn try_from(r: ClampRaw) -> Result<Self, Error> {
        Clamp::new(r.lower, r.upper)
    }
}

/// A [`FieldOfView`] as read, before its constructors check it.
#[derive(serde::Deserialize)]
pub(crate) struct FieldOfViewRaw {
    max_range: f32,
    angle: f32,
    min_range: f32,
    below_min: BelowMinRange,
    no_echo: NoEcho,
    no_return_at: f32,
}

impl TryFrom<FieldOfViewRaw> for FieldOfView {
    type Error = Error;
    fn try_from(r: FieldOfViewRaw) -> Result<Self, Error> {
        FieldOfView::new(r.max_range, r.angle, r.min_range)?
            .with_no_echo(r.no_echo)?
            .with_no_return_at(r.no_return_at)
            .map(|f| f.with_below_min_range(r.below_min))
    }
}
