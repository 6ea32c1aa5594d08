//! The robustness figures of the first proposed design: the VM map and the uncertainty
//! study, computed on the design and the nominal model of the run. Each caption and the
//! numbers for `report.json` state the model studied (its source and parameters).

use serde_json::{Value, json};

use flexarm_control::analysis::{FreqGrid, VmMapSpec};
use flexarm_scenario::pipeline::SceneRun;
use flexarm_scenario::plan::ScenePlan;
use flexarm_scenario::verdict::LoopVerdict;

use super::{Figure, VM_MAP_GRID, quoted, sig};
use crate::error::Result;
use crate::study::scene::{self, UncertaintySettings};
use crate::study::uncertainty::{self, model_text};
use crate::study::vm_map::{self, VmMapStudy};

/// The robustness figures of the first proposed controller: the VM map over plant gain and
/// delay and the uncertainty study (Figs. 7, 10 and 12), on the very controller that ran and
/// the scene's nominal model (its own `R0`) for the map, the controller's design model for
/// the uncertainty study ([`scene::uncertainty_study`], as `flexarm analyze uncertainty
/// --scene` builds it), with their numbers for `report.json`.
///
/// # Errors
/// A study or figure that fails.
pub fn robustness_figures(plan: &ScenePlan, report: &SceneRun) -> Result<(Vec<Figure>, Value)> {
    let Some((d, design)) = scene::first_proposed(&report.designs) else {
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
        controller,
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
        stop: None,
    })?;
    let settings = UncertaintySettings::REPORT;
    let source = scene::model_source(plan, d, &report.ident, report.backend);
    let unc = uncertainty::compute(&scene::uncertainty_study(
        d,
        design,
        source.clone(),
        &settings,
        None,
    )?)?;
    let studied = format!("P0 = {source}: {}", model_text(&unc.nominal));
    // The nominal loop's verdict: an unstable one has no vector margin to show.
    let nominal_verdict = LoopVerdict::continuous(Some(vm.nominal_unstable_poles));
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
                 with the scene's nominal R0 (the plant's nominal model: {}) ({} × {} grid, {} \
                 frequencies); VM = 0 is the stability boundary; the scene's nominal point K = \
                 {}, Td = {} s has VM {}.",
                quoted(&d.name),
                sig(d.model.gain),
                sig(d.model.delay_s),
                model_text(nominal),
                VM_MAP_GRID.0,
                VM_MAP_GRID.1,
                VM_MAP_GRID.2,
                sig(nominal.gain),
                sig(nominal.delay_s),
                nominal_verdict.margin_or_note(Some(vm.nominal_vm), sig)
            ),
            svg: vm_map::to_svg(&vm)?,
        },
        Figure {
            file: "uncertainty.svg".into(),
            section: section.clone(),
            caption: format!(
                "Multiplicative perturbations |Δm(jω)| of ±{} % on each of the 8 parameters \
                 against 1/|T0(jω)| (the paper's Fig. 10) on {studied}: {passed} of {} pass \
                 test (23).",
                sig(100.0 * settings.variation),
                unc.perturbations.len()
            ),
            svg: uncertainty::fig10_svg(&unc)?,
        },
        Figure {
            file: "mismatch.svg".into(),
            section,
            caption: format!(
                "Flexible modes unmodelled and K, Td +{} % (the paper's Fig. 12), the plant's \
                 R0 that of {studied}: {}.",
                sig(100.0 * settings.mismatch),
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
            "family": {
                "source": "the plant's nominal model (its R0; K and Td on the grid)",
                "text": model_text(nominal),
                "parameters": flexarm_scenario::pipeline::model_json(nominal),
            },
            "nominal_vm": vm.nominal_vm,
            "nominal_vm_map": vm.nominal_vm_map,
            "closed_loop_stable": nominal_verdict.stable(),
            "unstable_poles": vm.nominal_unstable_poles,
            "stable_fraction": vm.stable_fraction(),
            "boundary_disagreements": vm.disagreements().len(),
        },
        "uncertainty": {
            "settings": settings.to_json(),
            "perturbations": unc.perturbations.len(),
            "passed": passed,
            "verdicts": scene::verdicts_json(&unc),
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
