//! On noise-free sampled data of the paper's plant (one mode), every parameter comes out
//! within 0.1 % and the delay within 0.1 ms.

use crate::common;

use flexarm_control::PlantModel;
use flexarm_ident::{Comparison, FitOptions, FrfOptions, estimate, fit, run};

#[test]
fn noise_free_time_domain_record_of_the_paper_plant() {
    let truth = PlantModel::paper();
    let ms = common::paper_excitation();
    let mut plant = common::SimPlant::new(&truth, ms.dt_s());
    let record = run(&mut plant, &ms).expect("experiment");
    assert_eq!(record.torque_nm.len(), 60_000);
    let frf = estimate(&record, &FrfOptions::default()).expect("estimate");
    let id = fit(&frf, &FitOptions::default()).expect("fit");
    let cmp = Comparison::new(&id, &truth);
    println!("{cmp}\n{:?}", id.quality);
    for row in &cmp.rows {
        if row.name == "delay_s" {
            assert!(row.abs_err.abs() < 1e-4, "{}: {}", row.name, row.abs_err);
        } else {
            assert!(row.rel_err.abs() < 1e-3, "{}: {}", row.name, row.rel_err);
        }
    }
    id.model.validate().expect("valid model");
}
