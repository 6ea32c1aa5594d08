//! The reference table itself: one row per field of the scene format, in section order, one
//! file per group of sections.
//!
//! ```text
//! scene       description, [sim], [arm] (physical, target, transfer-function forms), [arm.beam],
//!             [log], [motor], [delay], [sensor], [identification]
//! controller  [[controller]] (every kind) and [controller.tune]
//! case        [[case]], [[expect]]
//! ```

use super::FieldRef;

mod case;
mod controller;
mod scene;

/// The table's groups, in section order.
const GROUPS: [&[FieldRef]; 3] = [scene::SCENE, controller::CONTROLLER, case::CASE_EXPECT];

/// Every field of the scene format, in section order.
pub fn all() -> impl Iterator<Item = &'static FieldRef> {
    GROUPS.iter().flat_map(|group| group.iter())
}
