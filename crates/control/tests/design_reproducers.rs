//! Designs that used to be refused although the interpolation (10)–(11) has a solution
//! (the two reproducers of the issue "every design the math allows"), with the runner's
//! defaults: the paper's `R̂0` in the controller and `R0` in the plant, `ε = 0.1 ms`,
//! `dt = 1 ms`.

use flexarm_control::PlantModel;
use flexarm_control::analysis::{FreqGrid, OpenLoop};
use flexarm_control::design::{DesignParams, Prefilter, PrefilterRule, R0Hat, SmithDesign};
use flexarm_control::metrics::residual_max_abs;
use flexarm_control::realtime::DiscreteSmith;
use flexarm_control::sim::{LinearLoop, Scenario};

const DT_S: f64 = 1e-3;

fn params(gain_hat: f64, delay_hat_s: f64, a: f64, e: f64, f: f64, wd: f64) -> DesignParams {
    DesignParams {
        a,
        e,
        f,
        disturbance_freq_rad_s: wd,
        gain_hat,
        delay_hat_s,
        r0_hat: Some(R0Hat::from_model(&PlantModel::paper())),
        epsilon_s: 1e-4,
        prefilter: Prefilter::Auto,
    }
}

/// Sinusoidal input disturbance at ωd on `plant`: the largest |y| over the last two periods
/// after `settle_s`, relative to the amplitude.
fn sine_residual(design: &SmithDesign, plant: &PlantModel, settle_s: f64) -> f64 {
    let wd = design.disturbance_freq_rad_s();
    let period = 2.0 * std::f64::consts::PI / wd;
    let mut c = DiscreteSmith::from_design(design, DT_S, None).expect("discrete controller");
    let mut lp = LinearLoop::new(plant, DT_S).expect("whole-sample delay");
    let r = lp
        .run(
            &mut c,
            &Scenario::input_sine(settle_s + 2.0 * period, 1.0, wd),
        )
        .expect("valid scenario");
    assert!(!r.diverged(), "{:?}", r.outcome);
    residual_max_abs(&r.t_s, &r.y, 0.0, 2.0 * period).expect("valid")
}

#[test]
fn auto_prefilter_without_a_negative_real_zero_yields_the_design() {
    // flexarm design --gain 10.38472658071877 --delay 0.752 --a 0.2131762773130296
    //   --e 3.52837455460014 --f 6.976942116303754 --disturbance-frequency 4.969707645482876
    let p = params(
        10.384_726_580_718_77,
        0.752,
        0.213_176_277_313_029_6,
        3.528_374_554_600_14,
        6.976_942_116_303_754,
        4.969_707_645_482_876,
    );
    let d = SmithDesign::new(&p).expect("the design exists");
    assert_eq!(d.prefilter_rule(), PrefilterRule::UnityNoNegativeRealZero);
    assert_eq!(d.prefilter_tau_s(), None);
    assert!(d.negative_real_zeros().expect("roots").is_empty());
    // The nominal loop (plant = model) is stable and rejects ωd in discrete time.
    let plant = PlantModel {
        gain: p.gain_hat,
        delay_s: p.delay_hat_s,
        ..PlantModel::paper()
    };
    let ol = OpenLoop::from_plant(&plant, &d.c1()).expect("open loop");
    assert!(ol.stability().expect("verdict").is_stable());
    let m = ol.margins(&FreqGrid::default()).expect("margins");
    assert!(m.vector_margin > 0.0 && m.vector_margin < 1.0, "{m:?}");
    // Slowest closed-loop pole: −a = −0.213 (transient e^{−0.213 t}); 150 s is ample.
    let res = sine_residual(&d, &plant, 150.0);
    assert!(res < 1e-9, "residual {res}");
}

#[test]
fn low_disturbance_frequency_with_a_long_delay_is_rejected_exactly_in_discrete_time() {
    // flexarm design --gain 23.219211749483122 --delay 0.772 --a 2.092159965506961
    //   --e 5.87193255975538 --f 6.947007337797507 --disturbance-frequency 0.32592927176513564
    //   --plant-gain 19.53139381327245 --plant-delay 1.262
    let p = params(
        23.219_211_749_483_122,
        0.772,
        2.092_159_965_506_961,
        5.871_932_559_755_38,
        6.947_007_337_797_507,
        0.325_929_271_765_135_64,
    );
    let d = SmithDesign::new(&p).expect("the design exists");
    let c = DiscreteSmith::from_design(&d, DT_S, None).expect("discrete controller at 1 ms");
    assert_eq!(c.window().full_taps(), 772);
    let plant = PlantModel {
        gain: 19.531_393_813_272_45,
        delay_s: 1.262,
        ..PlantModel::paper()
    };
    let ol = OpenLoop::from_plant(&plant, &d.c1()).expect("open loop");
    // That plant (Td − T̂d = 0.49 s, K/K̂ = 0.84) is beyond the loop's robustness: the
    // exact-delay verdict is "unstable", so no rejection is to be expected on it.
    assert!(!ol.stability().expect("verdict").is_stable());
    // Nominal plant: stable by construction, ωd rejected to rounding.
    let nominal = PlantModel {
        gain: p.gain_hat,
        delay_s: p.delay_hat_s,
        ..PlantModel::paper()
    };
    let res = sine_residual(&d, &nominal, 60.0);
    assert!(res < 1e-9, "nominal residual {res}");
}
