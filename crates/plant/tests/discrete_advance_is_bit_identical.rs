//! `DiscreteSs::advance` (unrolled fixed-order paths and the general path) gives bit-identical
//! states to the plain definition `x ← Σ_j Ad[i][j] x[j] + Bd[i] u` summed in order, for every
//! order from 0 to 23 (so both the specialised and the fallback orders are covered).

use flexarm_control::DiscreteSs;
use flexarm_control::SplitMix64;
use nalgebra::{DMatrix, DVector};

fn reference_advance(ad: &DMatrix<f64>, bd: &[f64], x: &[f64], u: f64) -> Vec<f64> {
    (0..x.len())
        .map(|i| (0..x.len()).map(|j| ad[(i, j)] * x[j]).sum::<f64>() + bd[i] * u)
        .collect()
}

#[test]
fn advance_matches_the_ordered_sum_bit_for_bit() {
    let mut rng = SplitMix64::new(7);
    for n in 0..24usize {
        // A contraction (entries in ±0.9/n) so that long runs stay finite.
        let scale = 0.9 / n.max(1) as f64;
        let ad = DMatrix::from_fn(n, n, |_, _| (2.0 * rng.next_open01() - 1.0) * scale);
        let bd: Vec<f64> = (0..n).map(|_| rng.next_open01() - 0.5).collect();
        let cd: Vec<f64> = (0..n).map(|_| rng.next_open01() - 0.5).collect();
        let mut sys = DiscreteSs::new(
            ad.clone(),
            DVector::from_column_slice(&bd),
            DVector::from_column_slice(&cd),
            0.25,
            1e-3,
        );
        let mut x = vec![0.0; n];
        for k in 0..200 {
            let u = rng.next_normal() + f64::from(k % 3);
            let y_ref = cd.iter().zip(&x).map(|(c, v)| c * v).sum::<f64>() + 0.25 * u;
            let y = sys.step(u);
            assert_eq!(y.to_bits(), y_ref.to_bits(), "n = {n}, k = {k}: output");
            x = reference_advance(&ad, &bd, &x, u);
            for (i, (a, b)) in sys.state().iter().zip(&x).enumerate() {
                assert_eq!(a.to_bits(), b.to_bits(), "n = {n}, k = {k}, state {i}");
            }
        }
        assert_eq!(sys.state().len(), n);
    }
}
