//! The producers of the scene log: [`RunLogger`] turns one (controller, case) run's samples
//! and poses into messages while the loop runs, [`log_identification`] the identification
//! record; both write to a [`SourceWriter`]. [`RunLogOptions`] are the strides and the encoding.
//!
//! **Frame tree** of a run (`<run>` = `<controller>/<case>`), each transform relative to its
//! parent, so Foxglove shows the arm as one kinematic chain:
//!
//! ```text
//! world ─▶ <run>/hub ─▶ <run>/segment1 ─▶ … ─▶ <run>/segment<n> ─▶ <run>/tip
//!   (the run's offset along y;           (segment i in segment i−1:   (length of the last
//!    the hub's world pose)                the joint angle and link)     segment along +x)
//! ```
//! Composed from `world` along the chain, the frames equal the bodies' world poses
//! ([`chain_transforms`]).

use flexarm_control::sim::Sample;
use flexarm_ident::Record;
use flexarm_plant::PlantParams;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::encode::FlatEncoder;
use super::flat::FlatSchema;
use super::foxglove::{
    FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA, FramePose, LinkShape, SCENE_UPDATE,
    arm_scene_update, frame_transforms_descriptor, frame_transforms_json_into,
    frame_transforms_protobuf_into, scene_update_schema,
};
use super::sink::ChannelSpec;
use super::stream::{SourceChannel, SourceWriter};
use super::writer::{McapLogError, Result};
use crate::options::{Encoding, RunLogOptions};

/// Distance between the arms of consecutive runs in the 3D view (m).
pub const RUN_SPACING_M: f64 = 1.0;

pub(crate) fn ns(t_s: f64) -> u64 {
    (t_s * 1e9).round().max(0.0) as u64
}

/// The frame ids of one run: hub, `segment1` … `segment<n>`, tip.
#[must_use]
pub fn run_frames(controller: &str, case: &str, segments: usize) -> Vec<String> {
    let mut ids = vec![format!("{controller}/{case}/hub")];
    ids.extend((1..=segments).map(|i| format!("{controller}/{case}/segment{i}")));
    ids.push(format!("{controller}/{case}/tip"));
    ids
}

/// The chained transforms of one pose sample: `world → frames[0]` (the hub's world pose,
/// shifted by `offset_y` m), `frames[i-1] → frames[i]` (body `i` in body `i − 1`), and the
/// last body → tip (`tip_length_m` along its +x). `world` holds the bodies' world poses
/// (hub first), `frames` one more id than bodies. Returns `(parent, child, pose in parent)`.
#[must_use]
pub fn chain_transforms<'a>(
    frames: &'a [String],
    world: &[Isometry3<f64>],
    offset_y: f64,
    tip_length_m: f64,
) -> Vec<(&'a str, &'a str, Isometry3<f64>)> {
    let mut out = Vec::with_capacity(world.len() + 1);
    let shift = Isometry3::from_parts(
        Translation3::new(0.0, offset_y, 0.0),
        UnitQuaternion::identity(),
    );
    for (i, pose) in world.iter().enumerate() {
        let Some(child) = frames.get(i) else { break };
        if i == 0 {
            out.push(("world", child.as_str(), shift * pose));
        } else {
            out.push((
                frames[i - 1].as_str(),
                child.as_str(),
                world[i - 1].inverse() * pose,
            ));
        }
    }
    if let (Some(last), Some(tip)) = (world.len().checked_sub(1), frames.get(world.len())) {
        out.push((
            frames[last].as_str(),
            tip.as_str(),
            Isometry3::from_parts(
                Translation3::from(Vector3::new(tip_length_m, 0.0, 0.0)),
                UnitQuaternion::identity(),
            ),
        ));
    }
    out
}

fn frame_pose<'a>((parent, child, iso): &(&'a str, &'a str, Isometry3<f64>)) -> FramePose<'a> {
    let t = iso.translation.vector;
    let q = iso.rotation.coords; // [i, j, k, w]
    (parent, child, [t[0], t[1], t[2]], [q[0], q[1], q[2], q[3]])
}

/// What a [`RunLogger`] needs to know about its run.
#[derive(Debug, Clone, Copy)]
pub struct RunInfo<'a> {
    /// Controller name.
    pub controller: &'a str,
    /// Case name.
    pub case: &'a str,
    /// `Proposed` or `Baseline` (schema `flexarm.LoopSignals.<kind>`).
    pub kind: &'a str,
    /// Names of the controller's internal signals (logged as `c_<name>`).
    pub signal_names: &'a [&'a str],
    /// Index of the run (its arm is drawn `index × RUN_SPACING_M` along y).
    pub index: usize,
}

/// Streams one run's loop signals and arm poses into its [`SourceWriter`].
#[derive(Debug)]
pub struct RunLogger {
    out: SourceWriter,
    signals: FlatEncoder,
    loop_ch: SourceChannel,
    tf_ch: SourceChannel,
    frames: Vec<String>,
    offset_y: f64,
    tip_length_m: f64,
    signal_stride: usize,
    pose_stride: usize,
    encoding: Encoding,
    r_filtered: Option<usize>,
    values: Vec<f64>,
}

impl RunLogger {
    /// Registers the run's channels (`/loop/<run>`, `/arm/<run>/tf`, `/arm/<run>/links`) and
    /// writes the arm's links (`SceneUpdate` at t = 0).
    ///
    /// # Errors
    /// [`McapLogError::Invalid`] for repeated signal names.
    pub fn new(
        mut out: SourceWriter,
        run: &RunInfo<'_>,
        params: &PlantParams,
        settings: &RunLogOptions,
    ) -> Result<Self> {
        let internal: Vec<String> = run.signal_names.iter().map(|n| format!("c_{n}")).collect();
        let mut fields: Vec<&str> = vec!["t", "r", "r_filtered", "y", "u", "d", "e"];
        fields.extend(internal.iter().map(String::as_str));
        let schema = FlatSchema::new(&format!("flexarm.LoopSignals.{}", run.kind), &fields)?;
        let signals = FlatEncoder::new(schema, settings.encoding);
        let loop_ch =
            out.channel(signals.channel(&format!("/loop/{}/{}", run.controller, run.case)));
        let tf_topic = format!("/arm/{}/{}/tf", run.controller, run.case);
        let tf_ch = out.channel(match settings.encoding {
            Encoding::Json => {
                ChannelSpec::json(&tf_topic, FRAME_TRANSFORMS, FRAME_TRANSFORMS_SCHEMA)
            }
            Encoding::Protobuf => {
                ChannelSpec::protobuf(&tf_topic, FRAME_TRANSFORMS, &frame_transforms_descriptor())
            }
        });
        let links_ch = out.channel(ChannelSpec::json(
            &format!("/arm/{}/{}/links", run.controller, run.case),
            SCENE_UPDATE,
            scene_update_schema(),
        ));
        let segments = &params.arm.segments;
        let frames = run_frames(run.controller, run.case, segments.len());
        let links: Vec<LinkShape<'_>> = frames[..=segments.len()]
            .iter()
            .enumerate()
            .map(
                |(i, id)| match i.checked_sub(1).and_then(|s| segments.get(s)) {
                    None => (id.as_str(), 0.04, 0.05),
                    Some(s) => (id.as_str(), s.length_m, 0.01),
                },
            )
            .collect();
        let links_msg =
            serde_json::to_vec(&arm_scene_update(0, &links)).map_err(|e| McapLogError::Json {
                what: "cannot serialise the arm's SceneUpdate".into(),
                cause: e,
            })?;
        out.message(links_ch, 0, links_msg);
        let tip_length_m = segments.last().map_or(0.0, |s| s.length_m);
        Ok(Self {
            out,
            loop_ch,
            tf_ch,
            frames,
            offset_y: RUN_SPACING_M * run.index as f64,
            tip_length_m,
            signal_stride: settings.signal_stride.max(1),
            pose_stride: settings.pose_stride.max(1),
            encoding: settings.encoding,
            r_filtered: run.signal_names.iter().position(|n| *n == "r_filtered"),
            values: vec![0.0; fields.len()],
            signals,
        })
    }

    /// Logs the loop signals of sample `s` when it falls on the signal stride.
    pub fn sample(&mut self, s: &Sample<'_>) {
        if !s.k.is_multiple_of(self.signal_stride) {
            return;
        }
        let rf = self
            .r_filtered
            .and_then(|i| s.signals.get(i))
            .copied()
            .unwrap_or(s.r);
        let v = &mut self.values;
        v[..7].copy_from_slice(&[s.t_s, s.r, rf, s.y, s.u, s.d, rf - s.y]);
        for (dst, src) in v[7..].iter_mut().zip(s.signals) {
            *dst = *src;
        }
        let signals = &self.signals;
        self.out
            .message_with(self.loop_ch, ns(s.t_s), |out| signals.encode_into(v, out));
    }

    /// Whether sample `k` falls on the pose stride.
    #[must_use]
    pub fn wants_pose(&self, k: usize) -> bool {
        k.is_multiple_of(self.pose_stride)
    }

    /// Logs the chained frame transforms of the bodies' world poses at `t_s` (skipped when a
    /// pose is not finite).
    pub fn pose(&mut self, t_s: f64, world: &[Isometry3<f64>]) {
        let chain = chain_transforms(&self.frames, world, self.offset_y, self.tip_length_m);
        let poses: Vec<FramePose<'_>> = chain.iter().map(frame_pose).collect();
        if !poses
            .iter()
            .all(|(_, _, t, q)| t.iter().chain(q).all(|v| v.is_finite()))
        {
            return;
        }
        let t = ns(t_s);
        let encoding = self.encoding;
        self.out.message_with(self.tf_ch, t, |out| match encoding {
            Encoding::Json => frame_transforms_json_into(out, t, &poses),
            Encoding::Protobuf => frame_transforms_protobuf_into(out, t, &poses),
        });
    }

    /// Sends what is buffered and ends the run's source.
    pub fn finish(mut self) {
        self.out.flush();
    }
}

/// Streams the identification record (`/identification`, every sample) into `out`.
pub fn log_identification(mut out: SourceWriter, rec: &Record, encoding: Encoding) {
    let schema = FlatSchema::new(
        "flexarm.IdentificationSample",
        &["t", "torque_nm", "rate_rad_s"],
    )
    .and_then(|s| {
        s.with_descriptions(&[
            "time (s)",
            "excitation torque command (N·m)",
            "measured hub rate (rad/s)",
        ])
    });
    let schema = match schema {
        Ok(s) => s,
        Err(e) => return out.fail(e),
    };
    let enc = FlatEncoder::new(schema, encoding);
    let ch = out.channel(enc.channel("/identification"));
    for (k, (u, y)) in rec.torque_nm.iter().zip(&rec.rate_rad_s).enumerate() {
        if !out.is_open() {
            break;
        }
        let t = k as f64 * rec.dt_s;
        out.message_with(ch, ns(t), |buf| enc.encode_into(&[t, *u, *y], buf));
    }
    out.flush();
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_chain_composes_back_to_the_world_poses() {
        let frames = run_frames("c", "k", 2);
        assert_eq!(
            frames,
            ["c/k/hub", "c/k/segment1", "c/k/segment2", "c/k/tip"]
        );
        let rot = |a: f64| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a);
        let world = [
            Isometry3::from_parts(Translation3::new(0.0, 0.0, 0.1), rot(0.3)),
            Isometry3::from_parts(Translation3::new(0.01, 0.02, 0.1), rot(0.5)),
            Isometry3::from_parts(Translation3::new(0.3, 0.2, 0.1), rot(0.9)),
        ];
        let chain = chain_transforms(&frames, &world, 2.0, 0.25);
        assert_eq!(chain.len(), 4);
        assert_eq!(chain[0].0, "world");
        let mut acc = Isometry3::identity();
        let shift = Isometry3::translation(0.0, 2.0, 0.0);
        for (i, (_, child, rel)) in chain.iter().enumerate() {
            acc *= rel;
            assert_eq!(*child, frames[i]);
            let expect = match world.get(i) {
                Some(w) => shift * w,
                None => shift * world[2] * Isometry3::translation(0.25, 0.0, 0.0),
            };
            assert!((acc.to_homogeneous() - expect.to_homogeneous()).norm() < 1e-12);
        }
    }
}
