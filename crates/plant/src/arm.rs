//! The arm as a rapier3d multibody (reduced coordinates).
//!
//! ```text
//! ground (fixed) ──revolute z──▶ hub ──revolute z + spring k1──▶ segment 1 ── … ──▶ segment n
//! ```
//! * Compliance is the joint's implicit spring (`MultibodyJoint::set_spring`). It behaves like
//!   backward Euler and adds a numerical damper `k·h` (h = dt/substeps); the joint's
//!   generalised damping is set to `c − k·h` so that the net scheme is symplectic Euler with an
//!   implicit damper `c`.
//! * rapier's default damping of 0.1 on every free multibody DoF (the hub too) is replaced by
//!   the hub friction (default 0) once the fixed root has collapsed (after a zero-dt step).
//! * Input: a torque about z on the hub body, constant over a sample (`add_torque`).
//!   Output: the hub rate from `generalized_velocity()` at the hub's `assembly_id`.
//! * Gravity is off; bodies never sleep; no colliders.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;

use crate::error::{Error, Result};
use crate::params::{ArmParams, SimParams};

/// Index of the free angular axis of a revolute joint in rapier's spatial DoF layout (the
/// joint frame maps the revolute axis onto its local x, so this is `AngX` = 3).
const REVOLUTE_DOF: usize = 3;

/// The rapier multibody arm.
pub struct RapierArm {
    params: ArmParams,
    sim: SimParams,
    world: PhysicsWorld,
    hub: RigidBodyHandle,
    segments: Vec<RigidBodyHandle>,
    multibody: MultibodyIndex,
    /// `assembly_id` of the hub and of each segment's joint.
    dof_ids: Vec<usize>,
    /// Link ids (for coordinates).
    link_ids: Vec<usize>,
}

impl std::fmt::Debug for RapierArm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RapierArm")
            .field("params", &self.params)
            .field("sim", &self.sim)
            .finish_non_exhaustive()
    }
}

fn engine(what: &str) -> Error {
    Error::Engine { what: what.into() }
}

impl RapierArm {
    /// Builds the multibody for `params`, stepped at `sim.dt_s` with `sim.substeps`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for invalid parameters; [`Error::Engine`] if rapier does not
    /// accept the chain.
    pub fn new(params: &ArmParams, sim: &SimParams) -> Result<Self> {
        params.validate()?;
        sim.validate()?;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::ZERO;
        world.integration_parameters.dt = sim.dt_s;
        world.integration_parameters.num_solver_iterations = sim.substeps;
        // No colliders and no position constraints: the stabilization pass and CCD have nothing
        // to do (the trajectory is bit-identical without them) but cost ~1 % of a step.
        world
            .integration_parameters
            .num_internal_stabilization_iterations = 0;
        world.integration_parameters.max_ccd_substeps = 0;

        let ground = world.insert_body(RigidBodyBuilder::fixed());
        let jh = params.hub_inertia_kg_m2;
        let hub = world.insert_body(
            RigidBodyBuilder::dynamic()
                .can_sleep(false)
                .additional_mass_properties(MassProperties::new(
                    Vector::ZERO,
                    1.0,
                    Vector::new(jh, jh, jh),
                )),
        );
        let mut joints = Vec::with_capacity(params.segments.len() + 1);
        joints.push(
            world
                .multibody_joints
                .insert(ground, hub, RevoluteJointBuilder::new(Vector::Z), true)
                .ok_or_else(|| engine("hub joint rejected"))?,
        );
        let mut parent = hub;
        let mut anchor = params.hub_radius_m;
        let mut x = params.hub_radius_m;
        let mut segments = Vec::with_capacity(params.segments.len());
        for s in &params.segments {
            let i = s.inertia_kg_m2;
            let body = world.insert_body(
                RigidBodyBuilder::dynamic()
                    .can_sleep(false)
                    .translation(Vector::new(x, 0.0, 0.0))
                    .additional_mass_properties(MassProperties::new(
                        Vector::new(s.com_m, 0.0, 0.0),
                        s.mass_kg,
                        Vector::new(i, i, i),
                    )),
            );
            let joint = RevoluteJointBuilder::new(Vector::Z)
                .local_anchor1(Vector::new(anchor, 0.0, 0.0))
                .local_anchor2(Vector::ZERO);
            let handle = world
                .multibody_joints
                .insert(parent, body, joint, true)
                .ok_or_else(|| engine("segment joint rejected"))?;
            let (mb, link) = world
                .multibody_joints
                .get_mut(handle)
                .ok_or_else(|| engine("segment joint not found"))?;
            mb.link_mut(link)
                .ok_or_else(|| engine("segment link not found"))?
                .joint
                .set_spring(REVOLUTE_DOF, s.joint_stiffness_nm_per_rad, 0.0);
            joints.push(handle);
            segments.push(body);
            parent = body;
            anchor = s.length_m;
            x += s.length_m;
        }

        // A zero-dt step applies the topology (the fixed root collapses and the DoF vectors
        // are resized) without advancing time.
        let dt = world.integration_parameters.dt;
        world.integration_parameters.dt = 0.0;
        world.step();
        world.integration_parameters.dt = dt;

        let mb_link = *world
            .multibody_joints
            .rigid_body_link(hub)
            .ok_or_else(|| engine("hub is not in a multibody"))?;
        let multibody = mb_link.multibody;
        let mut dof_ids = Vec::with_capacity(joints.len());
        let mut link_ids = Vec::with_capacity(joints.len());
        for h in &joints {
            let (mb, link) = world
                .multibody_joints
                .get(*h)
                .ok_or_else(|| engine("joint not found"))?;
            let l = mb.link(link).ok_or_else(|| engine("link not found"))?;
            dof_ids.push(l.assembly_id());
            link_ids.push(link);
        }
        let h = sim.substep_s();
        let mb = world
            .multibody_joints
            .get_multibody_mut(multibody)
            .ok_or_else(|| engine("multibody not found"))?;
        if mb.ndofs() != joints.len() || mb.damping().len() != joints.len() {
            return Err(engine(&format!(
                "expected {} DoFs, rapier has {} (damping vector {})",
                joints.len(),
                mb.ndofs(),
                mb.damping().len()
            )));
        }
        let damping = mb.damping_mut();
        damping[dof_ids[0]] = params.hub_friction_nms_per_rad;
        for (s, &id) in params.segments.iter().zip(&dof_ids[1..]) {
            damping[id] = s.joint_damping_nms_per_rad - s.joint_stiffness_nm_per_rad * h;
        }
        Ok(Self {
            params: params.clone(),
            sim: *sim,
            world,
            hub,
            segments,
            multibody,
            dof_ids,
            link_ids,
        })
    }

    /// Advances one sample with `torque_nm` (N·m) on the hub, constant over the sample.
    pub fn step(&mut self, torque_nm: f64) {
        if let Some(hub) = self.world.bodies.get_mut(self.hub) {
            hub.reset_torques(true);
            hub.add_torque(Vector::new(0.0, 0.0, torque_nm), true);
        }
        self.world.step();
    }

    fn multibody(&self) -> Option<&Multibody> {
        self.world.multibody_joints.get_multibody(self.multibody)
    }

    /// Generalised rates `[θ̇_hub, φ̇_1 … φ̇_n]` (rad/s).
    #[must_use]
    pub fn rates_rad_s(&self) -> Vec<f64> {
        match self.multibody() {
            Some(mb) => {
                let v = mb.generalized_velocity();
                self.dof_ids.iter().map(|&i| v[i]).collect()
            }
            None => vec![f64::NAN; self.dof_ids.len()],
        }
    }

    /// Hub rate (rad/s).
    #[must_use]
    pub fn hub_rate_rad_s(&self) -> f64 {
        self.multibody()
            .map_or(f64::NAN, |mb| mb.generalized_velocity()[self.dof_ids[0]])
    }

    /// Generalised coordinates `[θ_hub, φ_1 … φ_n]` (rad).
    #[must_use]
    pub fn angles_rad(&self) -> Vec<f64> {
        match self.multibody() {
            Some(mb) => self
                .link_ids
                .iter()
                .map(|&l| {
                    mb.link(l)
                        .map_or(f64::NAN, |k| k.joint().coords()[REVOLUTE_DOF])
                })
                .collect(),
            None => vec![f64::NAN; self.link_ids.len()],
        }
    }

    /// World pose of the hub and of each segment (frame at its proximal joint, x along it).
    #[must_use]
    pub fn world_from_bodies(&self) -> Vec<Isometry3<f64>> {
        std::iter::once(self.hub)
            .chain(self.segments.iter().copied())
            .map(|h| match self.world.bodies.get(h) {
                Some(b) => {
                    let p = b.position();
                    let q = p.rotation;
                    Isometry3::from_parts(
                        Translation3::new(p.translation.x, p.translation.y, p.translation.z),
                        UnitQuaternion::from_quaternion(Quaternion::new(q.w, q.x, q.y, q.z)),
                    )
                }
                None => Isometry3::from_parts(
                    Translation3::from(Vector3::repeat(f64::NAN)),
                    UnitQuaternion::identity(),
                ),
            })
            .collect()
    }

    /// Rebuilds the arm at rest.
    ///
    /// # Errors
    /// As [`Self::new`].
    pub fn reset(&mut self) -> Result<()> {
        *self = Self::new(&self.params, &self.sim)?;
        Ok(())
    }
}

/// World poses of hub and segments from the generalised coordinates (planar forward
/// kinematics; the same frames as [`RapierArm::world_from_bodies`]).
#[must_use]
pub fn planar_poses(arm: &ArmParams, angles_rad: &[f64]) -> Vec<Isometry3<f64>> {
    let mut out = Vec::with_capacity(arm.segments.len() + 1);
    let mut alpha = angles_rad.first().copied().unwrap_or(0.0);
    let mut p = Vector3::zeros();
    out.push(Isometry3::from_parts(
        Translation3::from(p),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), alpha),
    ));
    let mut reach = arm.hub_radius_m;
    for (j, s) in arm.segments.iter().enumerate() {
        p += Vector3::new(alpha.cos(), alpha.sin(), 0.0) * reach;
        alpha += angles_rad.get(j + 1).copied().unwrap_or(0.0);
        out.push(Isometry3::from_parts(
            Translation3::from(p),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), alpha),
        ));
        reach = s.length_m;
    }
    out
}
