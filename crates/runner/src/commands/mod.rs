//! One module per subcommand.

pub mod analyze;
pub mod check;
pub mod design;
pub mod identify;
pub mod report;
pub mod run;
pub mod sweep;
