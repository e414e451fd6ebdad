//! The rapier reduced-coordinate multibody model of a [`System`]: the object is the
//! free-floating root (6 degrees of freedom), the robots its branches. Built from the `System`
//! alone. The joints follow the command in one of two ways ([`JointDrive`]):
//!
//! * **kinematic** (the default): every robot joint is a rapier kinematic joint, its rate
//!   written into the generalized velocity and held exactly through the sample (its degree of
//!   freedom leaves the mass matrix, its acceleration is zero). rapier does not move the rest
//!   of the system when a prescribed rate changes, so `apply` does what a prescribed-motion
//!   drive does in other engines: the joint-only impulse `dv_f = -M_ff^-1 M_fj dqdot_j` on the
//!   free root, from rapier's own mass matrix (assembled from each link's body Jacobian and the
//!   engine's mass properties, never from the analytic model), which keeps the total momentum
//!   across the change to round-off;
//! * **motor**: an acceleration-based velocity motor per joint, which trails the command.
//!
//! The traps of rapier 0.36 (`shared/ENGINE-NOTES.md`) and what is done about each:
//! * every multibody degree of freedom, the free root's included, starts with a damping of 0.1,
//!   an external torque on the floating system: zeroed after the last joint is inserted;
//! * additional mass properties are applied only at the first step: applied at once;
//! * initial angles go through the joint coordinates, then forward kinematics; velocities
//!   through the generalized velocity (never through the rigid bodies);
//! * link `linvel()/angvel()` lag: twists are read as body Jacobian times generalized velocity,
//!   joint rates from each link's joint velocity;
//! * the free root's linear velocity is, for rapier's dynamics and body Jacobians, the velocity
//!   of the root's *centre of mass* (its children are reached through `shift02` from it), but
//!   rapier integrates the root's position as if it were the velocity of the root's *frame
//!   origin* and turns the root about that origin: a root whose centre of mass is off its frame
//!   origin by `c` drifts by `(R(t) - R(0)) c` (0.17 m for a 30 deg turn of an object carrying a
//!   merged grasp link 0.33 m off centre). The engine's root frame is therefore put at the
//!   object's centre of mass (a pure translation, undone wherever a pose crosses the plant's
//!   boundary); for a root whose centre of mass is its origin nothing changes.

use super::build::{read_mass_properties, rigid_body, to_iso};
use super::joint::{engine_joint, generic_joint};
use super::settings::{EngineSettings, JointDrive};
use super::world::World;
use crate::algorithms::kinematics::Kinematics;
use crate::algorithms::momentum::total_momentum;
use crate::algorithms::NumericError;
use crate::model::System;
use crate::plant::{Plant, PlantError, PlantKind, Readings, Role, Sizing};
use crate::state::{State, Twist};
use nalgebra::{DVector, Matrix3, Matrix6, Matrix6xX, Translation3, Vector3, Vector6};
use rapier3d_f64::prelude::*;

/// rapier's reduced-coordinate multibody.
pub static MULTIBODY: PlantKind = PlantKind {
    name: "multibody",
    description: "rapier3d-f64 reduced-coordinate multibody, the object its free root",
    role: Role::Engine,
    build: |sys, initial, s| Ok(Box::new(MultibodyPlant::new(sys, initial, &s.engine)?)),
    settings: |s| {
        let e = &s.engine;
        match e.drive {
            JointDrive::Kinematic => serde_json::json!({
                "substeps": e.substeps,
                "drive": e.drive.name(),
            }),
            JointDrive::Motor => serde_json::json!({
                "substeps": e.substeps,
                "drive": e.drive.name(),
                "pgs_iterations": e.pgs_iterations,
                "motor_gain": e.motor_gain,
            }),
        }
    },
    substeps: |s| s.engine.substeps,
    set_substeps: |s, n| {
        s.engine.substeps = n;
        s.engine.auto_substeps = false;
    },
    // First order in the substep (README, the engine table): pilots at 2 and 4 substeps sit
    // in that regime on every shipped scenario.
    sizing: Sizing::Pilots {
        first_pilot: 2,
        auto: |s| s.engine.auto_substeps,
    },
};

/// The multibody plant.
#[derive(Clone)]
pub struct MultibodyPlant {
    sys: System,
    spec: EngineSettings,
    world: World,
    handles: Vec<RigidBodyHandle>,
    joint_handles: Vec<MultibodyJointHandle>,
    /// Multibody link id of each body.
    links: Vec<usize>,
    /// Index into the generalized velocity of each joint's coordinate.
    dofs: Vec<usize>,
    /// Indices into the generalized velocity of the free root's six degrees of freedom.
    free: [usize; 6],
    /// Mass, centre of mass and inertia (body frame) of each body as the engine has them.
    mprops: Vec<(f64, Vector3<f64>, Matrix3<f64>)>,
    /// The object's centre of mass in its frame when it is not the origin: the engine's root
    /// frame sits there (`X_engine = X_object * T(c)`).
    root_com: Option<Vector3<f64>>,
    index: MultibodyIndex,
    time: f64,
}

impl MultibodyPlant {
    /// Builds the multibody for `sys` at the configuration `initial`, at rest.
    pub fn new(sys: &System, initial: &State, spec: &EngineSettings) -> Result<Self, PlantError> {
        let fail = |reason: String| PlantError::Build {
            plant: MULTIBODY.name,
            reason,
        };
        // A motor-driven joint that moves no mass has a zero row in rapier's mass matrix, whose
        // solve then gives NaN (measured); a kinematic joint leaves the mass matrix, so the
        // kinematic drive takes it (its column of J* is zero, as the engine's).
        if spec.drive == JointDrive::Motor {
            if let Some(j) = (0..sys.dof()).find(|&j| sys.moves_no_mass(j)) {
                let joint = &sys.joints[j];
                return Err(fail(format!(
                    "joint '{}' moves only massless bodies ('{}' and beyond): with drive = \
                     motor its row of rapier's mass matrix is zero and the solve is singular; \
                     use drive = kinematic",
                    joint.name, sys.bodies[joint.child].name
                )));
            }
        }
        let mut world = World::new(spec);
        let kin = Kinematics::of(sys, initial);
        let root_com = (sys.bodies[0].com != Vector3::zeros()).then_some(sys.bodies[0].com);
        let engine = engine_frames(sys, root_com);
        let handles: Vec<RigidBodyHandle> = engine
            .bodies
            .iter()
            .enumerate()
            .map(|(i, b)| {
                let pose = match (i, root_com) {
                    (0, Some(c)) => kin.pose[0] * Translation3::from(c),
                    _ => kin.pose[i],
                };
                world.bodies.insert(rigid_body(b, &pose))
            })
            .collect();
        let mut joint_handles = vec![MultibodyJointHandle::invalid(); sys.dof()];
        for &b in sys.order.iter().skip(1) {
            let j = sys.parent_joint[b].unwrap_or(0);
            let joint = &engine.joints[j];
            let (parent, child) = (handles[joint.parent], handles[joint.child]);
            let set = &mut world.multibody_joints;
            let inserted = match spec.drive {
                JointDrive::Kinematic => {
                    set.insert_kinematic(parent, child, generic_joint(joint, None), true)
                }
                JointDrive::Motor => set.insert(
                    parent,
                    child,
                    generic_joint(joint, Some(spec.motor_gain)),
                    true,
                ),
            };
            joint_handles[j] =
                inserted.ok_or_else(|| fail(format!("rapier refused joint '{}'", joint.name)))?;
        }
        world.apply_mass_properties();
        let link_of = |h: RigidBodyHandle| world.multibody_joints.rigid_body_link(h).copied();
        let root =
            link_of(handles[0]).ok_or_else(|| fail("the object is not in a multibody".into()))?;
        let index = root.multibody;
        let mut links = Vec::with_capacity(handles.len());
        for &h in &handles {
            let l = link_of(h).ok_or_else(|| fail("a body is not in the multibody".into()))?;
            if l.multibody != index {
                return Err(fail("the bodies form more than one multibody".into()));
            }
            links.push(l.id);
        }
        let mb = world
            .multibody_joints
            .get_multibody_mut(index)
            .ok_or_else(|| fail("multibody missing".into()))?;
        // The hidden damping: an external torque on a system that must conserve momentum.
        mb.damping_mut().fill(0.0);
        let dofs: Vec<usize> = (0..sys.dof())
            .map(|j| {
                mb.link(links[sys.joints[j].child])
                    .map(|l| l.assembly_id())
                    .unwrap_or(0)
            })
            .collect();
        // The root's free joint owns the first six degrees of freedom.
        let root_dof = mb.link(links[0]).map(|l| l.assembly_id()).unwrap_or(0);
        let free = std::array::from_fn(|i| root_dof + i);
        if dofs.iter().any(|d| free.contains(d)) {
            return Err(fail(
                "a joint shares the free root's degrees of freedom".into(),
            ));
        }
        let mprops = handles
            .iter()
            .map(|&h| read_mass_properties(&world.bodies[h]))
            .collect();
        let mut plant = Self {
            sys: sys.clone(),
            spec: *spec,
            world,
            handles,
            joint_handles,
            links,
            dofs,
            free,
            mprops,
            root_com,
            index,
            time: 0.0,
        };
        plant.set_configuration(initial)?;
        Ok(plant)
    }

    fn mb(&self) -> &Multibody {
        // The index was checked at construction and the multibody is never removed.
        self.world
            .multibody_joints
            .get_multibody(self.index)
            .expect("multibody exists for the plant's lifetime")
    }

    fn mb_mut(&mut self) -> &mut Multibody {
        self.world
            .multibody_joints
            .get_multibody_mut(self.index)
            .expect("multibody exists for the plant's lifetime")
    }

    /// The damping rapier applies to each degree of freedom (all zero after construction).
    pub fn damping(&self) -> DVector<f64> {
        self.mb().damping().clone()
    }

    /// Overwrites the damping of every degree of freedom. Only for showing the trap: rapier's
    /// default is 0.1 on every angular degree of freedom, the free root's included.
    pub fn set_damping(&mut self, value: f64) {
        self.mb_mut().damping_mut().fill(value);
    }

    /// Number of degrees of freedom of the multibody (6 for the free root plus the joints).
    pub fn ndofs(&self) -> usize {
        self.mb().ndofs()
    }

    /// Mass, centre of mass (body frame) and inertia (body frame) of each body as the engine
    /// has them.
    pub fn engine_mass_properties(&self) -> Vec<(f64, Vector3<f64>, Matrix3<f64>)> {
        let mut m = self.mprops.clone();
        if let Some(c) = self.root_com {
            // The engine's root frame sits at the object's centre of mass.
            m[0].1 += c;
        }
        m
    }

    /// The velocity change of the free root that keeps the engine's generalized momentum of
    /// its free degrees of freedom (the total linear momentum and the angular momentum about
    /// the root's origin) when the joint rates change by `dq`: `dv_f = -M_ff^-1 M_fj dq`,
    /// with `M = sum_i J_i^T diag(m_i E, I_i) J_i` over every link, `J_i` rapier's body
    /// Jacobian of the link (centre-of-mass velocity and angular velocity, world frame) and
    /// `m_i`, `I_i` the engine's own mass properties (the `augmented_mass` rapier assembles
    /// before it drops the kinematic rows, damping zeroed). rapier's own factorisation is of
    /// no use here: it lacks the `M_fj` block and is one substep old at the end of a step.
    fn free_impulse(&self, dq: &DVector<f64>) -> Result<Vector6<f64>, PlantError> {
        Ok(self.free_impulses(std::slice::from_ref(dq))?[0])
    }

    /// [`Self::free_impulse`] for each of several joint-rate changes, with one assembly of
    /// `M_ff` (each result the same arithmetic, bit for bit, as for that change alone).
    fn free_impulses(&self, dqs: &[DVector<f64>]) -> Result<Vec<Vector6<f64>>, PlantError> {
        let mb = self.mb();
        let dvs: Vec<DVector<f64>> = dqs
            .iter()
            .map(|dq| {
                let mut dv = DVector::zeros(mb.ndofs());
                for (j, &d) in self.dofs.iter().enumerate() {
                    dv[d] = dq[j];
                }
                dv
            })
            .collect();
        let mut mff = Matrix6::zeros();
        let mut rhs = vec![Vector6::zeros(); dvs.len()];
        for (b, &id) in self.links.iter().enumerate() {
            let (mass, _, inertia) = self.mprops[b];
            let Some(link) = mb.link(id) else { continue };
            let r = to_iso(link.local_to_world()).rotation.to_rotation_matrix();
            let mut w = Matrix6::zeros();
            w.fixed_view_mut::<3, 3>(0, 0)
                .copy_from(&(Matrix3::identity() * mass));
            w.fixed_view_mut::<3, 3>(3, 3)
                .copy_from(&(r.matrix() * inertia * r.matrix().transpose()));
            let jac = mb.body_jacobian(id);
            let jf = Matrix6::from_fn(|row, c| jac[(row, self.free[c])]);
            let wjf = w * jf;
            mff += jf.transpose() * wjf;
            for (rhs, dv) in rhs.iter_mut().zip(&dvs) {
                let moved: Vector6<f64> = jac * dv;
                *rhs -= wjf.transpose() * moved;
            }
        }
        let chol = mff.cholesky().ok_or(PlantError::Numeric {
            plant: self.name(),
            time: self.time,
            source: NumericError::Singular {
                what: "the engine's M_ff",
                condition: f64::INFINITY,
            },
        })?;
        Ok(rhs.iter().map(|r| chol.solve(r)).collect())
    }

    /// The object map of rapier's own mass matrix at the current configuration:
    /// `-M_ff^-1 M_fj` (the mass matrix of `free_impulse`, from rapier's body Jacobians
    /// and the engine's mass properties), each column the object's twist (centre-of-mass
    /// velocity, angular velocity, world frame; through rapier's body Jacobian of the root) per
    /// unit rate of one joint under zero momentum of the free root. No integration is in it.
    ///
    /// Computed on a copy brought to the configuration the plant reports ([`Plant::state`])
    /// by rapier's own forward kinematics: after a step the link frames and body Jacobians
    /// rapier keeps lag that configuration by round-off that grows over a run (measured on
    /// `ror`: 6.6e-13 of J* at sample 1200, against 4e-16 after the forward kinematics), which
    /// would blur a figure meant to sit at round-off.
    pub fn engine_object_map(&self) -> Result<Matrix6xX<f64>, PlantError> {
        let mut at = self.clone();
        at.set_configuration(&self.state())?;
        at.object_map_now()
    }

    /// [`Self::engine_object_map`] from the link frames and body Jacobians as they are.
    fn object_map_now(&self) -> Result<Matrix6xX<f64>, PlantError> {
        let n = self.sys.dof();
        let units: Vec<DVector<f64>> = (0..n)
            .map(|j| DVector::from_fn(n, |i, _| if i == j { 1.0 } else { 0.0 }))
            .collect();
        let dvf = self.free_impulses(&units)?;
        let mb = self.mb();
        let root = mb.body_jacobian(self.links[0]);
        let mut out = Matrix6xX::zeros(n);
        for (j, dvf) in dvf.iter().enumerate() {
            let mut v = DVector::zeros(mb.ndofs());
            for (i, &f) in self.free.iter().enumerate() {
                v[f] = dvf[i];
            }
            v[self.dofs[j]] = 1.0;
            let twist: Vector6<f64> = root * &v;
            out.set_column(j, &twist);
        }
        Ok(out)
    }

    /// Moves the system to `state` (root pose and joint coordinates) with forward kinematics.
    pub fn set_configuration(&mut self, state: &State) -> Result<(), PlantError> {
        let root: Pose = match self.root_com {
            Some(c) => (state.root * Translation3::from(c)).into(),
            None => state.root.into(),
        };
        let ci: Vec<usize> = self
            .sys
            .joints
            .iter()
            .map(|j| engine_joint(j.kind).coord)
            .collect();
        let links = self.links.clone();
        let dofs = self.dofs.clone();
        let children: Vec<usize> = self.sys.joints.iter().map(|j| j.child).collect();
        let h0 = self.handles[0];
        self.world.bodies[h0].set_position(root, true);
        let World {
            bodies,
            multibody_joints,
            ..
        } = &mut self.world;
        let mb = multibody_joints
            .get_multibody_mut(self.index)
            .expect("multibody exists");
        let mut disp = vec![0.0; mb.ndofs()];
        for j in 0..children.len() {
            let now = mb
                .link(links[children[j]])
                .map(|l| l.joint().coords()[ci[j]])
                .unwrap_or(0.0);
            disp[dofs[j]] = state.q[j] - now;
        }
        mb.apply_displacements(&disp);
        mb.forward_kinematics(bodies, true);
        mb.update_rigid_bodies(bodies, true);
        Ok(())
    }

    /// Sets the generalized velocity: the root's (velocity of the root frame's origin and
    /// angular velocity) and the joint rates.
    pub fn set_velocity(&mut self, root_origin: &Twist, qdot: &DVector<f64>) {
        let dofs = self.dofs.clone();
        let mb = self.mb_mut();
        let mut v = mb.generalized_velocity_mut();
        v.fill(0.0);
        for i in 0..3 {
            v[i] = root_origin.linear[i];
            v[3 + i] = root_origin.angular[i];
        }
        for (j, &d) in dofs.iter().enumerate() {
            v[d] = qdot[j];
        }
    }

    /// Twist of every body: body Jacobian times generalized velocity (velocity of the body's
    /// centre of mass and angular velocity, world frame).
    pub fn body_twists(&self) -> Vec<Twist> {
        let mb = self.mb();
        let v = mb.generalized_velocity();
        self.links
            .iter()
            .map(|&id| {
                let t: Vector6<f64> = mb.body_jacobian(id) * v;
                Twist::from_slice(t.as_slice())
            })
            .collect()
    }

    /// The engine settings.
    pub fn settings(&self) -> &EngineSettings {
        &self.spec
    }
}

impl Plant for MultibodyPlant {
    fn kind(&self) -> &'static PlantKind {
        &MULTIBODY
    }

    fn system(&self) -> &System {
        &self.sys
    }

    fn time(&self) -> f64 {
        self.time
    }

    fn state(&self) -> State {
        let mb = self.mb();
        let root = mb
            .link(self.links[0])
            .map(|l| match self.root_com {
                Some(c) => to_iso(l.local_to_world()) * Translation3::from(-c),
                None => to_iso(l.local_to_world()),
            })
            .unwrap_or_else(nalgebra::Isometry3::identity);
        let q = DVector::from_fn(self.sys.dof(), |j, _| {
            let joint = &self.sys.joints[j];
            mb.link(self.links[joint.child])
                .map(|l| l.joint().coords()[engine_joint(joint.kind).coord])
                .unwrap_or(f64::NAN)
        });
        State::new(root, q)
    }

    fn apply(&mut self, qdot: &DVector<f64>) -> Result<(), PlantError> {
        crate::plant::check_rates(self.name(), qdot, self.sys.dof())?;
        match self.spec.drive {
            JointDrive::Kinematic => {
                let v = self.mb().generalized_velocity();
                let dq = DVector::from_fn(self.sys.dof(), |j, _| qdot[j] - v[self.dofs[j]]);
                if dq.iter().all(|&x| x == 0.0) {
                    return Ok(());
                }
                let dvf = self.free_impulse(&dq)?;
                let (free, dofs) = (self.free, self.dofs.clone());
                let mut v = self.mb_mut().generalized_velocity_mut();
                for (i, &f) in free.iter().enumerate() {
                    v[f] += dvf[i];
                }
                // Assigned, not incremented: the held rate is the command to the last bit.
                for (j, &d) in dofs.iter().enumerate() {
                    v[d] = qdot[j];
                }
            }
            JointDrive::Motor => {
                let gain = self.spec.motor_gain;
                for j in 0..self.sys.dof() {
                    let axis = engine_joint(self.sys.joints[j].kind).axis;
                    if let Some((mb, link)) =
                        self.world.multibody_joints.get_mut(self.joint_handles[j])
                    {
                        if let Some(l) = mb.link_mut(link) {
                            l.joint.data.set_motor_velocity(axis, qdot[j], gain);
                        }
                    }
                }
            }
        }
        Ok(())
    }

    fn advance(&mut self, dt: f64) -> Result<(), PlantError> {
        self.world.step(dt);
        self.time += dt;
        let v = self.mb().generalized_velocity();
        let st = self.state();
        if !v.iter().all(|x| x.is_finite()) {
            return Err(PlantError::NotFinite {
                plant: self.name(),
                time: self.time,
            });
        }
        crate::plant::check_state(self.name(), &st, self.time)
    }

    fn readings(&self) -> Readings {
        let v = self.mb().generalized_velocity();
        let state = self.state();
        let twists = self.body_twists();
        let kin = Kinematics::of(&self.sys, &state);
        Readings {
            joint_rates: DVector::from_fn(self.sys.dof(), |j, _| v[self.dofs[j]]),
            object_twist: twists[0],
            momentum: total_momentum(&self.sys, &kin, &twists),
            state,
            joint_slip: 0.0,
        }
    }

    fn probe(
        &self,
        joint: usize,
        rate: f64,
        dt: f64,
    ) -> Option<Result<crate::plant::Probe, PlantError>> {
        let mut clone = self.clone();
        clone.set_velocity(&Twist::default(), &DVector::zeros(self.sys.dof()));
        Some(crate::plant::run_probe(&mut clone, joint, rate, dt))
    }

    fn model_object_map(&self) -> Option<Result<Matrix6xX<f64>, PlantError>> {
        Some(self.engine_object_map())
    }
}

/// The system as the engine builds it: with `root_com = Some(c)` the root body's frame moved to
/// its centre of mass (its `com` becomes zero, its inertia about the centre of mass in the same
/// axes is unchanged, and the joints hanging off it get `parent_frame = T(-c) parent_frame`), so
/// that rapier's free root turns about its centre of mass (see the module documentation).
fn engine_frames(sys: &System, root_com: Option<Vector3<f64>>) -> System {
    let mut engine = sys.clone();
    if let Some(c) = root_com {
        engine.bodies[0].com = Vector3::zeros();
        for joint in engine.joints.iter_mut().filter(|j| j.parent == 0) {
            joint.parent_frame = Translation3::from(-c) * joint.parent_frame;
        }
    }
    engine
}
