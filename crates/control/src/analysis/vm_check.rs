//! The VM map with its stability-boundary cells re-checked by the full verdict.
//!
//! ```text
//! vm_map (sampled winding, every cell)
//!   → boundary cells: a 4-neighbour has the other verdict (stable vs unstable)
//!   → each: χ = D + K·N1·e^{-Td s} split into terms whose roots are computed ONCE for the
//!           whole map (K scales a term, Td shifts it: neither moves its roots)
//!           → the adaptive argument-principle verdict (`rhp_zeros`), spread over threads
//! ```
//! A cell whose `Td` makes a term merge with another (e.g. `Td = 0` or `Td = T̂d`) falls back
//! to the generic verdict on the assembled `χ`, so the answer is always the one of
//! [`super::OpenLoop::stability`] for that plant.

use std::sync::atomic::AtomicBool;

use num_complex::Complex64;

use super::stability::{MAX_VERDICT_EVALUATIONS, Retarded, rhp_zeros, verdict};
use super::vm_map::{stopped, vm_map_with_stop};
use super::{OpenLoop, VmMap, VmMapSpec};
use crate::error::{Error, Result};
use crate::plant_model::PlantModel;
use crate::poly::Poly;
use crate::quasi::{DelayTerm, DelayTf, QuasiPoly};

/// A map cell next to the stability boundary, re-checked by the full verdict.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundaryCheck {
    /// Index of the gain in [`VmMap::gains`].
    pub i_gain: usize,
    /// Index of the delay in [`VmMap::delays_s`].
    pub j_delay: usize,
    /// Plant gain K.
    pub gain: f64,
    /// Plant delay Td (s).
    pub delay_s: f64,
    /// Unstable poles according to the map.
    pub map_unstable_poles: u32,
    /// Unstable poles according to the full verdict; `None` when the cell is on the boundary
    /// itself (a closed-loop pole numerically on the imaginary axis).
    pub verdict_unstable_poles: Option<u32>,
}

impl BoundaryCheck {
    /// Whether the map and the verdict disagree (a cell on the boundary itself agrees).
    #[must_use]
    pub fn disagrees(&self) -> bool {
        self.verdict_unstable_poles
            .is_some_and(|v| v != self.map_unstable_poles)
    }
}

/// A VM map and the re-check of every cell next to its stability boundary.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckedVmMap {
    /// The map.
    pub map: VmMap,
    /// Every cell with a 4-neighbour of the other verdict, delay-major order.
    pub boundary: Vec<BoundaryCheck>,
}

impl CheckedVmMap {
    /// The boundary cells where the map and the verdict disagree.
    #[must_use]
    pub fn disagreements(&self) -> Vec<BoundaryCheck> {
        self.boundary
            .iter()
            .filter(|b| b.disagrees())
            .copied()
            .collect()
    }
}

/// [`vm_map`](super::vm_map()), then every cell that has a 4-neighbour of the other
/// verdict is re-checked with the adaptive verdict of [`OpenLoop::stability`] for the plant
/// `K/s · R0 · e^{-Td s}` of that cell (roots of `χ`'s terms shared by all cells).
///
/// # Errors
/// See [`vm_map`](super::vm_map()); a verdict error other than [`Error::Numerical`] (a pole
/// on the axis, reported as `None`) is returned.
pub fn vm_map_checked(
    plant: &PlantModel,
    controller: &DelayTf,
    spec: &VmMapSpec,
) -> Result<CheckedVmMap> {
    vm_map_checked_with_stop(plant, controller, spec, None)
}

/// [`vm_map_checked`], looking at `stop` during the map
/// ([`super::vm_map_with_stop`]) and before every boundary cell's verdict: a map within
/// the largest documented grid can take hours, and a signal must end it.
///
/// # Errors
/// As [`vm_map_checked`]; [`Error::Interrupted`] once `stop` is raised.
pub fn vm_map_checked_with_stop(
    plant: &PlantModel,
    controller: &DelayTf,
    spec: &VmMapSpec,
    stop: Option<&AtomicBool>,
) -> Result<CheckedVmMap> {
    let map = vm_map_with_stop(plant, controller, spec, stop)?;
    let unit = PlantModel {
        gain: 1.0,
        delay_s: 0.0,
        ..plant.clone()
    };
    let a = OpenLoop::from_plant(&unit, controller)?;
    let family = Family::new(a.transfer())?;
    let cells = boundary_cells(&map);
    let threads = std::thread::available_parallelism()
        .map_or(1, std::num::NonZeroUsize::get)
        .clamp(1, 8);
    let chunk = cells.len().div_ceil(threads).max(1);
    let results: Vec<Result<Vec<BoundaryCheck>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = cells
            .chunks(chunk)
            .map(|part| {
                let (map, family) = (&map, &family);
                scope.spawn(move || {
                    part.iter()
                        .map(|&(i, j)| {
                            if stopped(stop) {
                                return Err(Error::Interrupted {
                                    what: "the VM map's boundary check".into(),
                                });
                            }
                            check_cell(map, family, i, j)
                        })
                        .collect::<Result<Vec<_>>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(Error::Numerical {
                        what: "boundary check thread panicked".into(),
                    })
                })
            })
            .collect()
    });
    let mut boundary = Vec::with_capacity(cells.len());
    for r in results {
        boundary.extend(r?);
    }
    Ok(CheckedVmMap { map, boundary })
}

fn boundary_cells(map: &VmMap) -> Vec<(usize, usize)> {
    let (ng, nd) = (map.gains().len(), map.delays_s().len());
    let stable = |i: usize, j: usize| map.is_stable(i, j) == Some(true);
    let mut cells = Vec::new();
    for j in 0..nd {
        for i in 0..ng {
            let s = stable(i, j);
            let differs = (i > 0 && stable(i - 1, j) != s)
                || (i + 1 < ng && stable(i + 1, j) != s)
                || (j > 0 && stable(i, j - 1) != s)
                || (j + 1 < nd && stable(i, j + 1) != s);
            if differs {
                cells.push((i, j));
            }
        }
    }
    cells
}

fn check_cell(map: &VmMap, family: &Family, i: usize, j: usize) -> Result<BoundaryCheck> {
    let (gain, delay_s) = (map.gains()[i], map.delays_s()[j]);
    let verdict = match family.stability(gain, delay_s) {
        Ok(v) => Some(u32::try_from(v).unwrap_or(u32::MAX)),
        Err(Error::Numerical { .. }) => None,
        Err(e) => return Err(e),
    };
    Ok(BoundaryCheck {
        i_gain: i,
        j_delay: j,
        gain,
        delay_s,
        map_unstable_poles: map.unstable_poles(i, j).unwrap_or(0),
        verdict_unstable_poles: verdict,
    })
}

/// `χ = D + K·N1·e^{-Td s}` for the loop `A = N1/D` with the roots of every term cached.
struct Family {
    a: DelayTf,
    den: Vec<(DelayTerm, Vec<Complex64>)>,
    num: Vec<(DelayTerm, Vec<Complex64>)>,
}

impl Family {
    fn new(a: &DelayTf) -> Result<Self> {
        let with_roots = |q: &QuasiPoly| -> Result<Vec<(DelayTerm, Vec<Complex64>)>> {
            q.terms()
                .iter()
                .map(|t| Ok((t.clone(), t.poly.roots()?)))
                .collect()
        };
        Ok(Self {
            a: a.clone(),
            den: with_roots(&a.den)?,
            num: with_roots(&a.num)?,
        })
    }

    /// The number of unstable closed-loop poles for plant gain `gain` and delay `delay_s`.
    fn stability(&self, gain: f64, delay_s: f64) -> Result<usize> {
        let mut terms: Vec<(Poly, f64, &[Complex64])> = self
            .den
            .iter()
            .map(|(t, r)| (t.poly.clone(), t.delay_s, r.as_slice()))
            .chain(
                self.num
                    .iter()
                    .map(|(t, r)| (t.poly.scale(gain), t.delay_s + delay_s, r.as_slice())),
            )
            .collect();
        terms.sort_by(|x, y| x.1.total_cmp(&y.1));
        // Terms that QuasiPoly would merge: assemble χ and take the generic verdict.
        let merges = terms
            .windows(2)
            .any(|w| (w[1].1 - w[0].1).abs() <= 1e-9 * w[0].1.abs().max(1.0));
        if merges {
            let chi = &self.a.den + &self.a.num.scale(gain).delay_by(delay_s)?;
            return Ok(rhp_zeros(&chi)?.unstable_poles);
        }
        let mut it = terms.into_iter();
        let Some((principal, shift, principal_roots)) = it.next() else {
            return Err(Error::Singular {
                what: "characteristic function is identically zero".into(),
            });
        };
        let (rest, rest_roots): (Vec<DelayTerm>, Vec<Vec<Complex64>>) = it
            .map(|(poly, d, r)| {
                (
                    DelayTerm {
                        poly,
                        delay_s: d - shift,
                    },
                    r.to_vec(),
                )
            })
            .unzip();
        let rt = Retarded::from_parts(principal, principal_roots.to_vec(), rest, rest_roots)?;
        let w_end = rt.dominance_freq(&[], 0.0)?;
        Ok(verdict(&rt, w_end, MAX_VERDICT_EVALUATIONS)?.unstable_poles)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::SmithDesign;

    #[test]
    fn cached_verdict_equals_the_full_one() {
        let c1 = SmithDesign::paper().expect("design").c1();
        let unit = PlantModel {
            gain: 1.0,
            delay_s: 0.0,
            ..PlantModel::paper()
        };
        let a = OpenLoop::from_plant(&unit, &c1).expect("loop");
        let family = Family::new(a.transfer()).expect("family");
        for (k, td) in [
            (20.0, 0.2),
            (20.0, 0.0),
            (35.0, 0.31),
            (55.0, 0.5),
            (5.0, 0.05),
        ] {
            let plant = PlantModel {
                gain: k,
                delay_s: td,
                ..PlantModel::paper()
            };
            let full = OpenLoop::from_plant(&plant, &c1)
                .expect("loop")
                .stability()
                .map(|v| v.unstable_poles);
            assert_eq!(
                family.stability(k, td).ok(),
                full.ok(),
                "K = {k}, Td = {td}"
            );
        }
    }
}
