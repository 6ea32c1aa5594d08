//! A small process-wide cache of designed multisines, so that every point of a sweep that
//! uses the same excitation shares one design.
//!
//! ```text
//! MultisineSpec ──▶ key: the exact bit pattern of every field (f64::to_bits, lengths, seeds)
//!   map lock ──▶ find or insert the key's slot (least recently used slot evicted when full)
//!   slot lock ──▶ design once (other threads asking for the same key wait, then share it)
//!             ──▶ Arc<Multisine>
//! ```
//! The map lock is held only to find the slot, never during a design, so different specs
//! are designed in parallel. A failed design is not stored (the next request tries again).
//! A cached multisine is the very value [`Multisine::new`] returns for that spec: the design
//! is deterministic, so sharing changes no result.

use std::sync::{Arc, Mutex, PoisonError};

use super::{Multisine, MultisineSpec};
use crate::error::Result;

/// Designs kept by the process-wide cache. A 10 s period at 1 kHz is 80 kB, so a full cache
/// holds about 1.3 MB; a sweep that varies the excitation over more specs than this keeps
/// designing (correct, only slower).
pub const SHARED_CAPACITY: usize = 16;

/// The exact bit pattern of a spec: two specs share a design only when every field is
/// bit-for-bit equal.
#[derive(Debug, Clone, PartialEq, Eq)]
struct Key(Vec<u64>);

impl Key {
    fn of(s: &MultisineSpec) -> Self {
        let mut k = vec![
            s.dt_s.to_bits(),
            s.period_s.to_bits(),
            s.band_lo_rad_s.to_bits(),
            s.band_hi_rad_s.to_bits(),
            s.n_lines as u64,
            s.amplitude_slope.to_bits(),
            s.peak_torque_nm.to_bits(),
            s.periods as u64,
            s.transient_periods as u64,
            s.seed,
            s.crest_iterations as u64,
            s.dense.len() as u64,
        ];
        if let Some(m) = &s.flatten_output_of {
            k.extend([
                1,
                m.gain.to_bits(),
                m.delay_s.to_bits(),
                m.motor.freq_rad_s.to_bits(),
                m.motor.damping.to_bits(),
            ]);
            for f in &m.modes {
                k.extend([
                    f.antiresonance_rad_s.to_bits(),
                    f.antiresonance_damping.to_bits(),
                    f.resonance_rad_s.to_bits(),
                    f.resonance_damping.to_bits(),
                ]);
            }
            k.push(m.modes.len() as u64);
        } else {
            k.push(0);
        }
        for d in &s.dense {
            k.extend([
                d.center_rad_s.to_bits(),
                d.half_width_rel.to_bits(),
                d.n_lines as u64,
            ]);
        }
        Self(k)
    }
}

type Slot = Arc<Mutex<Option<Arc<Multisine>>>>;

/// A bounded least-recently-used map from spec to design.
pub(super) struct SpecCache {
    capacity: usize,
    /// Oldest first; a hit moves its slot to the back.
    slots: Mutex<Vec<(Key, Slot)>>,
}

impl SpecCache {
    pub(super) const fn new(capacity: usize) -> Self {
        Self {
            capacity,
            slots: Mutex::new(Vec::new()),
        }
    }

    /// The shared design of `spec`, designing it with `design` on the first request.
    pub(super) fn get_or_design(
        &self,
        spec: MultisineSpec,
        design: impl FnOnce(MultisineSpec) -> Result<Multisine>,
    ) -> Result<Arc<Multisine>> {
        let key = Key::of(&spec);
        let slot = {
            // The map holds only complete entries, so a poisoned lock's data is still valid.
            let mut slots = self.slots.lock().unwrap_or_else(PoisonError::into_inner);
            let slot = match slots.iter().position(|(k, _)| *k == key) {
                Some(i) => slots.remove(i).1,
                None => Slot::default(),
            };
            if slots.len() >= self.capacity.max(1) {
                slots.remove(0);
            }
            slots.push((key, Arc::clone(&slot)));
            slot
        };
        let mut value = slot.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(ms) = value.as_ref() {
            return Ok(Arc::clone(ms));
        }
        let ms = Arc::new(design(spec)?);
        *value = Some(Arc::clone(&ms));
        Ok(ms)
    }

    #[cfg(test)]
    fn len(&self) -> usize {
        self.slots
            .lock()
            .unwrap_or_else(PoisonError::into_inner)
            .len()
    }
}

/// The process-wide cache behind [`Multisine::shared`].
pub(super) static SHARED: SpecCache = SpecCache::new(SHARED_CAPACITY);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::excitation::DenseBand;

    fn small(seed: u64) -> MultisineSpec {
        MultisineSpec {
            dt_s: 1e-2,
            period_s: 10.0,
            band_lo_rad_s: 1.0,
            band_hi_rad_s: 100.0,
            n_lines: 20,
            seed,
            crest_iterations: 5,
            ..MultisineSpec::default()
        }
    }

    #[test]
    fn same_spec_same_arc_and_bit_identical_to_a_fresh_design() {
        let spec = MultisineSpec {
            dense: vec![DenseBand {
                center_rad_s: 50.0,
                half_width_rel: 0.2,
                n_lines: 10,
            }],
            ..small(11)
        };
        let a = Multisine::shared(spec.clone()).expect("valid");
        let b = Multisine::shared(spec.clone()).expect("valid");
        assert!(Arc::ptr_eq(&a, &b));
        let fresh = Multisine::new(spec).expect("valid");
        let bits = |m: &Multisine| m.period().iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&a), bits(&fresh));
        assert_eq!(*a, fresh);
    }

    #[test]
    fn any_field_change_is_another_design() {
        let a = Multisine::shared(small(21)).expect("valid");
        let b = Multisine::shared(MultisineSpec {
            peak_torque_nm: 1.0 + f64::EPSILON,
            ..small(21)
        })
        .expect("valid");
        assert!(!Arc::ptr_eq(&a, &b));
        assert_ne!(a.period(), b.period());
        let c = Multisine::shared(MultisineSpec {
            dt_s: 1e-2 * (1.0 + 1e-15),
            ..small(21)
        })
        .expect("valid");
        assert!(!Arc::ptr_eq(&a, &c));
    }

    #[test]
    fn bounded_least_recently_used() {
        let cache = SpecCache::new(3);
        let calls = std::cell::Cell::new(0);
        let get = |seed| {
            cache
                .get_or_design(small(seed), |s| {
                    calls.set(calls.get() + 1);
                    Multisine::new(s)
                })
                .expect("valid")
        };
        let first = get(1);
        get(2);
        get(3);
        assert!(Arc::ptr_eq(&first, &get(1))); // hit: 1 is now the most recent
        assert_eq!(calls.get(), 3);
        get(4); // evicts 2, the least recently used
        assert_eq!(cache.len(), 3);
        assert!(Arc::ptr_eq(&first, &get(1)));
        get(2);
        assert_eq!(calls.get(), 5, "2 was evicted and designed again");
    }

    #[test]
    fn errors_are_not_cached_and_threads_share_one_design() {
        let cache = SpecCache::new(4);
        let e = cache.get_or_design(small(5), |_| {
            Err(crate::Error::ZeroExcitation {
                what: "test".into(),
            })
        });
        assert!(e.is_err());
        let ok = cache
            .get_or_design(small(5), Multisine::new)
            .expect("valid");
        let calls = std::sync::atomic::AtomicUsize::new(0);
        let got: Vec<Arc<Multisine>> = std::thread::scope(|s| {
            let hs: Vec<_> = (0..4)
                .map(|_| {
                    s.spawn(|| {
                        cache
                            .get_or_design(small(6), |spec| {
                                calls.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                                Multisine::new(spec)
                            })
                            .expect("valid")
                    })
                })
                .collect();
            hs.into_iter().map(|h| h.join().expect("thread")).collect()
        });
        assert_eq!(calls.load(std::sync::atomic::Ordering::SeqCst), 1);
        assert!(got.iter().all(|g| Arc::ptr_eq(g, &got[0])));
        assert!(Arc::ptr_eq(
            &ok,
            &cache
                .get_or_design(small(5), Multisine::new)
                .expect("valid")
        ));
    }
}
