//! The same system as ordinary rapier rigid bodies connected by impulse joints (maximal
//! coordinates), driven by the same velocity motors. Shown beside the multibody so users see
//! how the two engine formulations compare with each other and with the GJM; the joints are
//! enforced by iterative impulses and can slip, so this is not the reference.

use super::build::{read_mass_properties, rigid_body, to_iso, to_na};
use super::joint::{anchor_gap, coordinate, engine_joint, generic_joint, joint_frames, rate};
use super::settings::EngineSettings;
use super::settings::JointDrive;
use super::world::World;
use crate::algorithms::kinematics::Kinematics;
use crate::model::System;
use crate::plant::{Plant, PlantError, PlantKind, Readings, Role, Sizing};
use crate::state::{Momentum, State, Twist};
use nalgebra::{DVector, Isometry3, Vector3};
use rapier3d_f64::prelude::*;

/// rapier's rigid bodies with impulse joints.
pub static IMPULSE: PlantKind = PlantKind {
    name: "impulse",
    description: "rapier3d-f64 rigid bodies joined by impulse joints",
    role: Role::Engine,
    build: |sys, initial, s| Ok(Box::new(ImpulsePlant::new(sys, initial, &s.engine)?)),
    // The impulse joints always carry velocity motors, whatever `engine.drive` says.
    settings: |s| {
        let e = &s.engine;
        serde_json::json!({
            "substeps": e.substeps,
            "drive": JointDrive::Motor.name(),
            "pgs_iterations": e.pgs_iterations,
            "motor_gain": e.motor_gain,
        })
    },
    substeps: |s| s.engine.substeps,
    set_substeps: |s, n| {
        s.engine.substeps = n;
        s.engine.auto_substeps = false;
    },
    // Its joints are velocity motors solved by PGS: how far it is off is set by the PGS
    // iterations and the motor gain as much as by the step (README, the engine table), so
    // pilot runs in the step alone cannot size it.
    sizing: Sizing::Fixed {
        why: "not sized by its step: its joints are PGS-solved velocity motors, whose error \
              the PGS iterations (engine.pgs_iterations) set as much as the substeps",
        auto: |s| s.engine.auto_substeps,
    },
};

/// The impulse-joint plant.
#[derive(Clone)]
pub struct ImpulsePlant {
    sys: System,
    spec: EngineSettings,
    world: World,
    handles: Vec<RigidBodyHandle>,
    joint_handles: Vec<ImpulseJointHandle>,
    frames: Vec<(Isometry3<f64>, Isometry3<f64>)>,
    /// Last joint coordinates read, to unwrap revolute angles continuously.
    last_q: DVector<f64>,
    time: f64,
}

impl ImpulsePlant {
    /// Builds the rigid bodies at the forward-kinematics poses of `initial`, at rest, and joins
    /// them.
    pub fn new(sys: &System, initial: &State, spec: &EngineSettings) -> Result<Self, PlantError> {
        // rapier takes a zero mass as a zero *inverse* mass: a massless dynamic body would take
        // the joint impulses like an infinitely heavy one and hold the system (measured: the
        // momentum of a robot with a massless leaf drifts by 98 % of its scale).
        if let Some(b) = sys.bodies.iter().find(|b| b.is_massless()) {
            return Err(PlantError::Build {
                plant: IMPULSE.name,
                reason: format!(
                    "body '{}' is massless: rapier gives a massless rigid body an infinite \
                     effective mass (inverse mass 0), so its impulse joints would hold the \
                     system instead of following it; the multibody (drive = kinematic) \
                     represents it",
                    b.name
                ),
            });
        }
        let mut world = World::new(spec);
        let kin = Kinematics::of(sys, initial);
        let handles: Vec<RigidBodyHandle> = sys
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| world.bodies.insert(rigid_body(b, &kin.pose[i])))
            .collect();
        let joint_handles = sys
            .joints
            .iter()
            .map(|j| {
                world.impulse_joints.insert(
                    handles[j.parent],
                    handles[j.child],
                    generic_joint(j, Some(spec.motor_gain)),
                    true,
                )
            })
            .collect();
        world.apply_mass_properties();
        Ok(Self {
            frames: sys.joints.iter().map(joint_frames).collect(),
            sys: sys.clone(),
            spec: *spec,
            world,
            handles,
            joint_handles,
            last_q: initial.q.clone(),
            time: 0.0,
        })
    }

    fn pose(&self, body: usize) -> Isometry3<f64> {
        to_iso(self.world.bodies[self.handles[body]].position())
    }

    /// The joint coordinate from the two bodies' poses: the twist angle about (or offset along)
    /// the joint axis of the relative pose of the joint frames, unwrapped against `last`.
    fn coordinate(&self, j: usize, last: f64) -> f64 {
        let joint = &self.sys.joints[j];
        let (lf1, lf2) = &self.frames[j];
        let rel = lf1.inverse() * self.pose(joint.parent).inverse() * self.pose(joint.child) * lf2;
        coordinate(joint.kind, &rel, last)
    }

    /// Largest distance between the two bodies' copies of each joint's anchor \[m\]: how far
    /// the impulse joints have slipped.
    pub fn anchor_gap(&self) -> f64 {
        let mut worst: f64 = 0.0;
        for (j, joint) in self.sys.joints.iter().enumerate() {
            let (lf1, lf2) = &self.frames[j];
            let a = (self.pose(joint.parent) * lf1).translation.vector;
            let b = (self.pose(joint.child) * lf2).translation.vector;
            let k = self.pose(joint.parent).rotation * (lf1.rotation * Vector3::x());
            let gap = anchor_gap(joint.kind, &a, &b, &k);
            worst = worst.max(gap);
        }
        worst
    }

    /// Velocity of each body's centre of mass and its angular velocity, as rapier holds them.
    pub fn body_twists(&self) -> Vec<Twist> {
        self.handles
            .iter()
            .map(|&h| {
                let rb = &self.world.bodies[h];
                Twist {
                    linear: to_na(rb.linvel()),
                    angular: to_na(rb.angvel()),
                }
            })
            .collect()
    }

    /// The joint rates from the two bodies of each joint.
    fn joint_rates(&self) -> DVector<f64> {
        let tw = self.body_twists();
        DVector::from_fn(self.sys.dof(), |j, _| {
            let joint = &self.sys.joints[j];
            let (lf1, _) = &self.frames[j];
            let frame = self.pose(joint.parent) * lf1;
            let k = frame.rotation * Vector3::x();
            let com = |b: usize| to_na(self.world.bodies[self.handles[b]].center_of_mass());
            rate(
                joint.kind,
                &frame,
                &k,
                (&tw[joint.parent], com(joint.parent)),
                (&tw[joint.child], com(joint.child)),
            )
        })
    }

    /// Total momentum from rapier's own body velocities (linear, and angular about the world
    /// origin).
    fn momentum(&self) -> Momentum {
        let mut m = Momentum::default();
        for (i, &h) in self.handles.iter().enumerate() {
            let rb = &self.world.bodies[h];
            let r = to_na(rb.center_of_mass());
            let rot = rb.position().rotation;
            let rm: nalgebra::UnitQuaternion<f64> = rot.into();
            let r3 = rm.to_rotation_matrix().into_inner();
            let inertia = r3 * self.sys.bodies[i].inertia * r3.transpose();
            let p = self.sys.bodies[i].mass * to_na(rb.linvel());
            m.linear += p;
            m.angular += inertia * to_na(rb.angvel()) + r.cross(&p);
        }
        m
    }

    /// Mass, centre of mass and inertia (body frame) of each body as the engine has them.
    pub fn engine_mass_properties(&self) -> Vec<(f64, Vector3<f64>, nalgebra::Matrix3<f64>)> {
        self.handles
            .iter()
            .map(|&h| read_mass_properties(&self.world.bodies[h]))
            .collect()
    }

    /// The engine settings.
    pub fn settings(&self) -> &EngineSettings {
        &self.spec
    }
}

impl Plant for ImpulsePlant {
    fn kind(&self) -> &'static PlantKind {
        &IMPULSE
    }

    fn system(&self) -> &System {
        &self.sys
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn state(&self) -> State {
        let q = DVector::from_fn(self.sys.dof(), |j, _| self.coordinate(j, self.last_q[j]));
        State::new(self.pose(0), q)
    }

    fn apply(&mut self, qdot: &DVector<f64>) -> Result<(), PlantError> {
        crate::plant::check_rates(self.name(), qdot, self.sys.dof())?;
        for (j, &h) in self.joint_handles.iter().enumerate() {
            let axis = engine_joint(self.sys.joints[j].kind).axis;
            if let Some(joint) = self.world.impulse_joints.get_mut(h, true) {
                joint
                    .data
                    .set_motor_velocity(axis, qdot[j], self.spec.motor_gain);
            }
        }
        Ok(())
    }

    fn advance(&mut self, dt: f64) -> Result<(), PlantError> {
        self.world.step(dt);
        self.time += dt;
        let st = self.state();
        self.last_q = st.q.clone();
        let ok = self
            .body_twists()
            .iter()
            .all(|t| t.to_vector().iter().all(|x| x.is_finite()));
        if !ok {
            return Err(PlantError::NotFinite {
                plant: self.name(),
                time: self.time,
            });
        }
        crate::plant::check_state(self.name(), &st, self.time)
    }

    fn readings(&self) -> Readings {
        Readings {
            joint_rates: self.joint_rates(),
            object_twist: self.body_twists()[0],
            momentum: self.momentum(),
            state: self.state(),
            joint_slip: self.anchor_gap(),
        }
    }

    fn probe(
        &self,
        joint: usize,
        rate: f64,
        dt: f64,
    ) -> Option<Result<crate::plant::Probe, PlantError>> {
        let mut clone = self.clone();
        for &h in &clone.handles {
            let rb = &mut clone.world.bodies[h];
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
        }
        Some(crate::plant::run_probe(&mut clone, joint, rate, dt))
    }
}
