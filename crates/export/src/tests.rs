use super::*;

/// `C0` is designed in discrete time with a disturbance frequency (as every built-in
/// design has), else held (ZOH), as `DiscreteSmith::new` does.
#[test]
fn the_c0_discretisation_follows_the_disturbance_frequency() {
    assert!(c0_discretisation(Some(1.5)).starts_with("designed in discrete time"));
    assert_eq!(c0_discretisation(None), "zoh");
}
