//! A simulator of the paper's experiment (§4.1): polygonal worlds, a sonar
//! model, robots that drive scripted paths or wander, and PNG pictures.
//!
//! std-only, behind the `sim` cargo feature; nothing in the no_std core
//! depends on it.

extern crate std;
