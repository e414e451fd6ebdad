//! What the two rapier3d-f64 formulations share: the physics world (zero gravity, no
//! colliders), the engine settings, and the translation of a [`System`](crate::model::System)'s bodies and joints
//! into rapier's mass properties and joints. Conversions between nalgebra and rapier's glam
//! types happen here and in the two plants only.

use crate::model::{Body, Joint, JointKind};
use nalgebra::{Isometry3, Matrix3, SymmetricEigen, UnitQuaternion, Vector3};
use rapier3d_f64::prelude::*;
use serde::{Deserialize, Serialize};

/// Engine settings (scenario section `[engine]`).
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSpec {
    /// Substeps per controller sample (rapier's `num_solver_iterations`).
    #[serde(default = "default_substeps")]
    pub substeps: usize,
    /// PGS iterations inside each substep (rapier's `num_internal_pgs_iterations`).
    #[serde(default = "default_pgs")]
    pub pgs_iterations: usize,
    /// Velocity-motor gain of every joint (`MotorModel::AccelerationBased`) \[1/s\].
    #[serde(default = "default_gain")]
    pub motor_gain: f64,
}

fn default_substeps() -> usize {
    128
}
fn default_pgs() -> usize {
    8
}
fn default_gain() -> f64 {
    1e5
}

impl Default for EngineSpec {
    fn default() -> Self {
        Self {
            substeps: default_substeps(),
            pgs_iterations: default_pgs(),
            motor_gain: default_gain(),
        }
    }
}

impl EngineSpec {
    /// Checks the settings; returns the field and rule broken.
    pub fn validate(&self) -> Result<(), crate::error::ModelError> {
        use crate::error::ModelError;
        if self.substeps == 0 {
            return Err(ModelError::new("engine.substeps", "must be at least 1"));
        }
        if self.pgs_iterations == 0 {
            return Err(ModelError::new(
                "engine.pgs_iterations",
                "must be at least 1",
            ));
        }
        if !(self.motor_gain.is_finite() && self.motor_gain > 0.0) {
            return Err(ModelError::new(
                "engine.motor_gain",
                "must be finite and > 0",
            ));
        }
        Ok(())
    }
}

/// Everything a rapier step needs. `PhysicsPipeline` holds only scratch space and is not
/// `Clone`, so a clone gets a fresh one.
pub struct World {
    /// Step length and solver settings.
    pub params: IntegrationParameters,
    pipeline: PhysicsPipeline,
    islands: IslandManager,
    broad_phase: DefaultBroadPhase,
    narrow_phase: NarrowPhase,
    /// The rigid bodies, one per model body.
    pub bodies: RigidBodySet,
    colliders: ColliderSet,
    /// Impulse joints (the `impulse` formulation).
    pub impulse_joints: ImpulseJointSet,
    /// Multibody joints (the `multibody` formulation).
    pub multibody_joints: MultibodyJointSet,
    soft_bodies: SoftBodySet,
    ccd_solver: CCDSolver,
}

impl Clone for World {
    fn clone(&self) -> Self {
        Self {
            params: self.params,
            pipeline: PhysicsPipeline::new(),
            islands: self.islands.clone(),
            broad_phase: self.broad_phase.clone(),
            narrow_phase: self.narrow_phase.clone(),
            bodies: self.bodies.clone(),
            colliders: self.colliders.clone(),
            impulse_joints: self.impulse_joints.clone(),
            multibody_joints: self.multibody_joints.clone(),
            soft_bodies: self.soft_bodies.clone(),
            ccd_solver: self.ccd_solver.clone(),
        }
    }
}

impl World {
    /// An empty world with the given settings.
    pub fn new(spec: &EngineSpec) -> Self {
        Self {
            params: IntegrationParameters {
                num_solver_iterations: spec.substeps,
                num_internal_pgs_iterations: spec.pgs_iterations,
                ..Default::default()
            },
            pipeline: PhysicsPipeline::new(),
            islands: IslandManager::new(),
            broad_phase: DefaultBroadPhase::default(),
            narrow_phase: NarrowPhase::new(),
            bodies: RigidBodySet::new(),
            colliders: ColliderSet::new(),
            impulse_joints: ImpulseJointSet::new(),
            multibody_joints: MultibodyJointSet::new(),
            soft_bodies: SoftBodySet::new(),
            ccd_solver: CCDSolver::new(),
        }
    }

    /// Advances the world by `dt` with zero gravity.
    pub fn step(&mut self, dt: f64) {
        self.params.dt = dt;
        self.pipeline.step(
            Vector::ZERO,
            &self.params,
            &mut self.islands,
            &mut self.broad_phase,
            &mut self.narrow_phase,
            &mut self.bodies,
            &mut self.colliders,
            &mut self.impulse_joints,
            &mut self.multibody_joints,
            &mut self.soft_bodies,
            &mut self.ccd_solver,
            &(),
            &(),
        );
    }

    /// Applies the bodies' additional mass properties now (rapier applies them only at the
    /// start of the first step otherwise, so Jacobians queried before it would be wrong).
    pub fn apply_mass_properties(&mut self) {
        let handles: Vec<RigidBodyHandle> = self.bodies.iter().map(|(h, _)| h).collect();
        for h in handles {
            self.bodies[h].recompute_mass_properties_from_colliders(&self.colliders);
        }
    }
}

/// The body's mass properties in rapier's form: mass, local centre of mass, principal moments
/// and the rotation of the principal frame. A diagonal tensor is passed as is (so the engine's
/// inertia equals the model's exactly); a full one through its eigen-decomposition.
pub fn mass_properties(body: &Body) -> MassProperties {
    let i = &body.inertia;
    let off = i[(0, 1)].abs() + i[(0, 2)].abs() + i[(1, 2)].abs();
    if off == 0.0 {
        return MassProperties::new(
            Vector::from(body.com),
            body.mass,
            Vector::new(i[(0, 0)], i[(1, 1)], i[(2, 2)]),
        );
    }
    let eig = SymmetricEigen::new(*i);
    let mut v = eig.eigenvectors;
    if v.determinant() < 0.0 {
        v.column_mut(2).neg_mut();
    }
    let rot = UnitQuaternion::from_matrix(&v);
    MassProperties::with_principal_inertia_frame(
        Vector::from(body.com),
        body.mass,
        Vector::from(eig.eigenvalues),
        rot.into(),
    )
}

/// Mass, centre of mass and inertia tensor (both in the body frame) that each of the rapier
/// bodies `handles` actually has, for comparison with the model.
pub fn engine_mass_properties(
    world: &World,
    handles: &[RigidBodyHandle],
) -> Vec<(f64, Vector3<f64>, Matrix3<f64>)> {
    handles
        .iter()
        .map(|&h| {
            let mp = world.bodies[h].mass_properties().local_mprops;
            let com: Vector3<f64> = mp.local_com.into();
            let inertia = rapier3d_f64::utils::mat_to_na(mp.reconstruct_inertia_matrix());
            (mp.mass(), com, inertia)
        })
        .collect()
}

/// A rotation taking the x axis to `axis` (rapier's one-dof joints move about or along the
/// joint frame's x axis).
fn align_x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        // axis = -x: half a turn about z.
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// The engine's free axis of a model joint.
pub fn motor_axis(kind: JointKind) -> JointAxis {
    match kind {
        JointKind::Revolute => JointAxis::AngX,
        JointKind::Prismatic => JointAxis::LinX,
    }
}

/// Index into rapier's `coords()` of a model joint's coordinate.
pub fn coord_index(kind: JointKind) -> usize {
    match kind {
        JointKind::Revolute => 3,
        JointKind::Prismatic => 0,
    }
}

/// The joint's two frames rotated so that rapier's x axis is the model axis:
/// `local_frame1 = parent_frame * A`, `local_frame2 = child_frame * A`, so that
/// `X_child = X_parent * lf1 * M_x(q) * lf2^-1 = X_parent * parent_frame * M_axis(q) * child_frame^-1`.
pub fn joint_frames(joint: &Joint) -> (Isometry3<f64>, Isometry3<f64>) {
    let a = Isometry3::from_parts(
        nalgebra::Translation3::identity(),
        align_x_to(&joint.axis.into_inner()),
    );
    (joint.parent_frame * a, joint.child_frame * a)
}

/// The rapier joint for a model joint: every axis locked but the joint's own, contacts off,
/// an acceleration-based velocity motor with target rate 0.
pub fn generic_joint(joint: &Joint, gain: f64) -> GenericJoint {
    let (lf1, lf2) = joint_frames(joint);
    let locked = match joint.kind {
        JointKind::Revolute => {
            JointAxesMask::LIN_AXES | JointAxesMask::ANG_Y | JointAxesMask::ANG_Z
        }
        JointKind::Prismatic => {
            JointAxesMask::LIN_Y | JointAxesMask::LIN_Z | JointAxesMask::ANG_AXES
        }
    };
    let axis = motor_axis(joint.kind);
    GenericJointBuilder::new(locked)
        .local_frame1(lf1.into())
        .local_frame2(lf2.into())
        .contacts_enabled(false)
        .motor_model(axis, MotorModel::AccelerationBased)
        .motor_velocity(axis, 0.0, gain)
        .build()
}

/// A dynamic, never-sleeping rigid body at `pose` with exactly the body's mass properties and
/// no collider (so no collider mass and no contacts).
pub fn rigid_body(body: &Body, pose: &Isometry3<f64>) -> RigidBody {
    RigidBodyBuilder::dynamic()
        .pose((*pose).into())
        .additional_mass_properties(mass_properties(body))
        .can_sleep(false)
        .build()
}

/// Converts a rapier pose to nalgebra.
pub fn to_iso(p: &Pose) -> Isometry3<f64> {
    (*p).into()
}

/// Converts a rapier vector to nalgebra.
pub fn to_na(v: Vector) -> Vector3<f64> {
    v.into()
}
