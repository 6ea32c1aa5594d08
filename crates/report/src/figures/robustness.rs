//! The robustness figures of the first proposed design: the VM map and the uncertainty
//! study, computed on the design and the nominal model of the run.

use serde_json::{Value, json};

use flexarm_control::analysis::{FreqGrid, VmMapSpec};
use flexarm_control::{BaselineTuning, SmithDesign};
use flexarm_scenario::design::DesignKind;
use flexarm_scenario::pipeline::SceneRun;

use super::{Figure, UNCERTAINTY_FREQ_POINTS, VM_MAP_GRID, quoted, sig};
use crate::error::{Error, Result};
use crate::study::uncertainty::{self, UncertaintyStudy};
use crate::study::vm_map::{self, VmMapStudy};

/// The robustness figures of the first proposed controller: the VM map over plant gain and
/// delay and the uncertainty study (Figs. 7, 10 and 12), on the very controller that ran and
/// the scene's nominal model (its own `R0`), with their numbers for `report.json`.
///
/// # Errors
/// A study or figure that fails.
pub fn robustness_figures(report: &SceneRun) -> Result<(Vec<Figure>, Value)> {
    let Some((d, design)) = report.designs.iter().find_map(|d| match &d.kind {
        DesignKind::Proposed(s) => Some((d, s)),
        _ => None,
    }) else {
        return Ok((Vec::new(), Value::Null));
    };
    // The plant the design's analysis used: the nominal model without the modes above
    // Nyquist its loop analysis left out, if any.
    let nominal = d
        .analysis
        .as_ref()
        .and_then(|a| a.omitted_above_nyquist.as_ref())
        .map_or(&report.ident.nominal, |o| &o.band.model);
    let controller = d.feedback()?;
    let vm = vm_map::compute(&VmMapStudy {
        family: nominal.clone(),
        nominal: nominal.clone(),
        controller: controller.clone(),
        spec: VmMapSpec {
            gain_min: 1.0,
            gain_max: 60.0,
            gain_points: VM_MAP_GRID.0,
            delay_min_s: 0.0,
            delay_max_s: 0.55,
            delay_points: VM_MAP_GRID.1,
            freqs: FreqGrid {
                min_rad_s: 1e-3,
                max_rad_s: vm_map::DEFAULT_FREQ_MAX_RAD_S,
                points: VM_MAP_GRID.2,
            },
        },
        auto_freq_max: true,
        label: format!(
            "{}: K̂ = {}, T̂d = {} s",
            quoted(&d.name),
            sig(d.model.gain),
            sig(d.model.delay_s)
        ),
    })?;
    // Fig. 12: the same design parameters for the rigid model, and the baseline's default.
    let mut rigid_params = design.params().clone();
    rigid_params.r0_hat = None;
    rigid_params.prefilter = flexarm_control::Prefilter::None;
    let rigid = SmithDesign::new(&rigid_params)
        .map_err(|e| Error::control("proposed design for the rigid model", e))?;
    let baseline = BaselineTuning::default_for(d.model.gain, d.model.delay_s)
        .and_then(|b| b.feedback_controller())
        .map_err(|e| Error::control("baseline controller", e))?;
    let unc = uncertainty::compute(&UncertaintyStudy {
        nominal: d.model.clone(),
        controller,
        variation: 0.2,
        random: 0,
        seed: 1,
        mismatch: 0.25,
        grid: FreqGrid {
            points: UNCERTAINTY_FREQ_POINTS,
            ..FreqGrid::default()
        },
        rigid_controllers: vec![
            ("proposed".to_string(), rigid.c1()),
            ("baseline".to_string(), baseline),
        ],
        stop: None,
    })?;
    let section = format!(
        "Robustness of {} (the nominal R0 as the plant family)",
        quoted(&d.name)
    );
    let passed = unc.perturbations.iter().filter(|p| p.test.passed).count();
    let figures = vec![
        Figure {
            file: "vm-map.svg".into(),
            section: section.clone(),
            caption: format!(
                "Vector margin of {} (K̂ = {}, T̂d = {} s) over plants K/s·R0·e^(−Td·s) \
                 with the scene's nominal R0 ({} × {} grid, {} frequencies); VM = 0 is the \
                 stability boundary; the scene's nominal point K = {}, Td = {} s has VM {}.",
                quoted(&d.name),
                sig(d.model.gain),
                sig(d.model.delay_s),
                VM_MAP_GRID.0,
                VM_MAP_GRID.1,
                VM_MAP_GRID.2,
                sig(nominal.gain),
                sig(nominal.delay_s),
                sig(vm.nominal_vm)
            ),
            svg: vm_map::to_svg(&vm)?,
        },
        Figure {
            file: "uncertainty.svg".into(),
            section: section.clone(),
            caption: format!(
                "Multiplicative perturbations |Δm(jω)| of ±20 % on each of the 8 parameters \
                 against 1/|T0(jω)| (the paper's Fig. 10): {passed} of {} pass test (23).",
                unc.perturbations.len()
            ),
            svg: uncertainty::fig10_svg(&unc)?,
        },
        Figure {
            file: "mismatch.svg".into(),
            section,
            caption: format!(
                "Flexible modes unmodelled and K, Td +25 % (the paper's Fig. 12): {}.",
                unc.mismatch
                    .iter()
                    .map(|m| format!(
                        "{} {}",
                        m.controller,
                        if m.test.passed { "passes" } else { "fails" }
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            svg: uncertainty::fig12_svg(&unc)?,
        },
    ];
    let numbers = json!({
        "controller": d.name,
        "vm_map": {
            "nominal_vm": vm.nominal_vm,
            "nominal_vm_map": vm.nominal_vm_map,
            "stable_fraction": vm.stable_fraction(),
            "boundary_disagreements": vm.disagreements().len(),
        },
        "uncertainty": {
            "perturbations": unc.perturbations.len(),
            "passed": passed,
            "mismatch": unc.mismatch.iter().map(|m| json!({
                "controller": m.controller,
                "passed": m.test.passed,
                "min_ratio": m.test.min_ratio,
                "worst_freq_rad_s": m.test.worst_freq_rad_s,
            })).collect::<Vec<_>>(),
        },
    });
    Ok((figures, numbers))
}
