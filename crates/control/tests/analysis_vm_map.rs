//! The VM map of Fig. 7: its stable/unstable flags agree with the adaptive stability verdict,
//! its VM with the full margin computation, and the nominal point has the nominal VM.

use flexarm_control::PlantModel;
use flexarm_control::analysis::{FreqGrid, OpenLoop, VmMapSpec, vm_map, vm_map_checked};
use flexarm_control::design::DesignParams;
use flexarm_control::design::SmithDesign;

fn plant(k: f64, td: f64) -> PlantModel {
    PlantModel {
        gain: k,
        delay_s: td,
        ..PlantModel::paper()
    }
}

#[test]
fn map_agrees_with_the_full_verdict_and_margins() {
    let d = SmithDesign::paper().expect("design");
    let c1 = d.c1();
    let spec = VmMapSpec {
        gain_points: 16,
        delay_points: 15,
        ..VmMapSpec::paper()
    };
    let map = vm_map(&PlantModel::paper(), &c1, &spec).expect("map");
    let (mut stable, mut unstable) = (0, 0);
    for (i, &k) in map.gains().iter().enumerate() {
        for (j, &td) in map.delays_s().iter().enumerate() {
            let ol = OpenLoop::from_plant(&plant(k, td), &c1).expect("loop");
            let Ok(v) = ol.stability() else {
                continue; // on the boundary
            };
            assert_eq!(
                map.unstable_poles(i, j),
                Some(v.unstable_poles as u32),
                "K = {k}, Td = {td}"
            );
            let vm = map.vm(i, j).expect("in range");
            if v.is_stable() {
                stable += 1;
                let full = ol
                    .margins(&FreqGrid::default())
                    .expect("margins")
                    .vector_margin;
                // The map's grid (2000 log points) is coarser than the margins', but both are
                // refined to the true minimum (seeds beside the pole at ωd, where |1 + G| dips
                // sharply at K = 1 and large Td; Brent's method at every local minimum).
                assert!(
                    (vm - full).abs() <= 1e-6 * full,
                    "K = {k}, Td = {td}: {vm} vs {full}"
                );
            } else {
                unstable += 1;
                assert_eq!(vm, 0.0);
            }
        }
    }
    assert!(
        stable > 50 && unstable > 50,
        "{stable} stable, {unstable} unstable"
    );
}

#[test]
fn nominal_point_has_the_nominal_vector_margin() {
    let d = SmithDesign::paper().expect("design");
    let spec = VmMapSpec {
        gain_min: 20.0,
        gain_max: 20.0,
        gain_points: 1,
        delay_min_s: 0.2,
        delay_max_s: 0.2,
        delay_points: 1,
        ..VmMapSpec::paper()
    };
    let map = vm_map(&PlantModel::paper(), &d.c1(), &spec).expect("map");
    let vm = map.vm(0, 0).expect("in range");
    assert!((vm - 0.6263).abs() < 0.002, "{vm}");
    assert_eq!(map.is_stable(0, 0), Some(true));
    assert_eq!(map.vm(1, 0), None);
}

#[test]
fn paper_map_has_a_stability_boundary_at_high_gain_and_delay() {
    let d = SmithDesign::paper().expect("design");
    let map = vm_map(&PlantModel::paper(), &d.c1(), &VmMapSpec::paper()).expect("map");
    let (ng, nd) = (map.gains().len(), map.delays_s().len());
    assert_eq!((ng, nd), (200, 200));
    // K = 60, Td = 0.55: unstable; K = 1, Td = 0: stable; VM ≤ 1 up to the finite grid
    // (|1 + G| → 1 as ω → ∞; at 3e3 rad/s it is within 1e-3 of 1).
    assert_eq!(map.is_stable(ng - 1, nd - 1), Some(false));
    assert_eq!(map.is_stable(0, 0), Some(true));
    assert!(
        map.values()
            .iter()
            .all(|&v| (0.0..=1.0 + 1e-3).contains(&v))
    );
}

#[test]
fn invalid_specs_are_errors() {
    let d = SmithDesign::paper().expect("design");
    let bad = VmMapSpec {
        gain_min: 0.0,
        ..VmMapSpec::paper()
    };
    assert!(vm_map(&PlantModel::paper(), &d.c1(), &bad).is_err());
    let short = VmMapSpec {
        freqs: FreqGrid {
            min_rad_s: 1e-3,
            max_rad_s: 10.0,
            points: 100,
        },
        ..VmMapSpec::paper()
    };
    // The grid ends before the delay-free term dominates: the tail would not be exact.
    assert!(vm_map(&PlantModel::paper(), &d.c1(), &short).is_err());
}

#[test]
fn checked_map_boundary_cells_agree_with_the_full_verdict() {
    // ε = 1e-4 as `flexarm analyze vm-map` by default: the grid must reach 4.8e4 rad/s.
    let mut p = DesignParams::paper();
    p.epsilon_s = 1e-4;
    let c1 = SmithDesign::new(&p).expect("design").c1();
    let mut spec = VmMapSpec {
        gain_points: 40,
        delay_points: 30,
        ..VmMapSpec::paper()
    };
    spec.freqs.max_rad_s = 4.8e4;
    let checked = vm_map_checked(&PlantModel::paper(), &c1, &spec).expect("map");
    assert_eq!(
        checked.map,
        vm_map(&PlantModel::paper(), &c1, &spec).expect("map")
    );
    assert!(checked.boundary.len() > 20, "{}", checked.boundary.len());
    assert!(
        checked.disagreements().is_empty(),
        "{:?}",
        checked.disagreements()
    );
    for b in &checked.boundary {
        assert_eq!(
            (
                checked.map.gains()[b.i_gain],
                checked.map.delays_s()[b.j_delay]
            ),
            (b.gain, b.delay_s)
        );
        // The cached verdict is the verdict of the assembled loop.
        let full = OpenLoop::from_plant(&plant(b.gain, b.delay_s), &c1)
            .expect("loop")
            .stability()
            .ok()
            .map(|v| v.unstable_poles as u32);
        assert_eq!(b.verdict_unstable_poles, full, "{b:?}");
    }
}

#[test]
fn pruned_kernel_equals_the_direct_one() {
    // The paper's grid (ε = 0, 3e3 rad/s is not enough: doubled as the command does) and
    // ε = 1e-4 with its 4.8e4 rad/s, on a 60 × 50 grid over the paper's ranges.
    for (eps, max_rad_s) in [(0.0, 6e3), (1e-4, 4.8e4)] {
        let mut p = DesignParams::paper();
        p.epsilon_s = eps;
        let c1 = SmithDesign::new(&p).expect("design").c1();
        let mut spec = VmMapSpec {
            gain_points: 60,
            delay_points: 50,
            ..VmMapSpec::paper()
        };
        spec.freqs.max_rad_s = max_rad_s;
        let fast = vm_map(&PlantModel::paper(), &c1, &spec).expect("map");
        let direct = flexarm_control::analysis::vm_map_direct(&PlantModel::paper(), &c1, &spec)
            .expect("map");
        let (ng, nd) = (fast.gains().len(), fast.delays_s().len());
        let mut unstable = 0;
        for j in 0..nd {
            for i in 0..ng {
                assert_eq!(fast.unstable_poles(i, j), direct.unstable_poles(i, j));
                let (a, b) = (fast.vm(i, j).expect("in"), direct.vm(i, j).expect("in"));
                assert!(
                    (a - b).abs() <= 1e-12 * b.max(1e-300),
                    "{i} {j}: {a} vs {b}"
                );
                unstable += usize::from(fast.is_stable(i, j) == Some(false));
            }
        }
        assert!(unstable > 100 && unstable < ng * nd - 100, "{unstable}");
    }
}
