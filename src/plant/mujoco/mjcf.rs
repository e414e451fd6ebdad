//! The MJCF text of a [`System`], generated in memory: the object a body with a free joint
//! whose frame sits at the object's centre of mass (as the rapier multibody's root, so that a
//! free joint's linear velocity is the velocity of the object's centre of mass), every robot
//! link a nested body with one hinge or slide joint, exactly the model's masses, centres of
//! mass and full inertia tensors (`fullinertia`), and everything that is not in the model off:
//! gravity, contacts and every constraint, joint damping, armature, friction loss, springs and
//! limits.

use super::settings::{Integrator, MujocoSettings};
use crate::model::{Body, JointKind, System};
use crate::plant::rapier::JointDrive;
use nalgebra::{Isometry3, Translation3, Vector3};
use std::fmt::Write;

/// Where each model body and joint ends up in the MuJoCo model built from [`mjcf`].
#[derive(Debug, Clone)]
pub(crate) struct Names;

impl Names {
    /// The MJCF name of model body `i`.
    pub(crate) fn body(i: usize) -> String {
        format!("b{i}")
    }
    /// The MJCF name of model joint `j`.
    pub(crate) fn joint(j: usize) -> String {
        format!("j{j}")
    }
}

/// The MuJoCo integrator that `settings` step with: with the kinematic drive the plant's own
/// RK4 only calls MuJoCo's forward dynamics, so the MJCF names Euler there (never stepped).
fn integrator(settings: &MujocoSettings) -> &'static str {
    match (settings.integrator, settings.drive) {
        (Integrator::Euler, _) => "Euler",
        (Integrator::Implicitfast, _) => "implicitfast",
        (Integrator::Rk4, JointDrive::Motor) => "RK4",
        (Integrator::Rk4, JointDrive::Kinematic) => "Euler",
    }
}

/// `x y z` of a vector, each number in Rust's shortest round-trip form (MuJoCo's parser reads it
/// back to the same bits).
fn v3(v: &Vector3<f64>) -> String {
    format!("{} {} {}", v.x, v.y, v.z)
}

/// `pos` and `quat` (MuJoCo's `w x y z`) of a pose.
fn pose_attrs(p: &Isometry3<f64>) -> String {
    let q = p.rotation.quaternion();
    format!(
        "pos=\"{}\" quat=\"{} {} {} {}\"",
        v3(&p.translation.vector),
        q.w,
        q.i,
        q.j,
        q.k
    )
}

/// The `<inertial>` of a body, its centre of mass at `com` in the MuJoCo body frame. A massless
/// body gets none (MuJoCo then gives it no mass).
fn inertial(body: &Body, com: &Vector3<f64>) -> String {
    if body.is_massless() {
        return String::new();
    }
    let i = &body.inertia;
    format!(
        "<inertial pos=\"{}\" mass=\"{}\" fullinertia=\"{} {} {} {} {} {}\"/>",
        v3(com),
        body.mass,
        i[(0, 0)],
        i[(1, 1)],
        i[(2, 2)],
        i[(0, 1)],
        i[(0, 2)],
        i[(1, 2)]
    )
}

/// The MJCF of `sys` with the object's frame at `root_pose` (the pose of its centre of mass,
/// object axes) and a timestep of `timestep` \[s\]. Joint coordinates are MuJoCo's `qpos0` = 0:
/// the configuration is set through `qpos` afterwards.
pub(crate) fn mjcf(sys: &System, settings: &MujocoSettings, timestep: f64) -> String {
    let c = sys.bodies[0].com;
    let mut children: Vec<Vec<usize>> = vec![Vec::new(); sys.bodies.len()];
    for &b in sys.order.iter().skip(1) {
        if let Some(j) = sys.parent_joint[b] {
            children[sys.joints[j].parent].push(b);
        }
    }
    let mut x = String::new();
    let _ = write!(
        x,
        "<mujoco model=\"freefloat\">\
         <compiler angle=\"radian\" inertiafromgeom=\"false\" balanceinertia=\"false\" \
         boundmass=\"0\" boundinertia=\"0\" autolimits=\"false\" fusestatic=\"false\"/>\
         <option timestep=\"{timestep}\" integrator=\"{}\" gravity=\"0 0 0\">\
         <flag constraint=\"disable\" contact=\"disable\" gravity=\"disable\" limit=\"disable\" \
         frictionloss=\"disable\" spring=\"disable\" damper=\"disable\" clampctrl=\"disable\" \
         warmstart=\"disable\"/></option>\
         <worldbody><body name=\"{}\" pos=\"{}\">\
         <freejoint name=\"root\"/>{}",
        integrator(settings),
        Names::body(0),
        v3(&c),
        inertial(&sys.bodies[0], &Vector3::zeros())
    );
    // Depth first, children in the model's order: the MuJoCo body tree is the model's.
    fn body(sys: &System, children: &[Vec<usize>], b: usize, c: &Vector3<f64>, x: &mut String) {
        let j = sys.parent_joint[b].unwrap_or(0);
        let joint = &sys.joints[j];
        // The joint frame in the parent's MuJoCo frame (the object's sits at its centre of mass).
        let parent_frame = if joint.parent == 0 {
            Translation3::from(-c) * joint.parent_frame
        } else {
            joint.parent_frame
        };
        // At q = 0 the child's frame is `P C^-1` in the parent's; the joint's point and axis are
        // given in the child's frame: `C`'s origin and `C`'s rotation of the axis.
        let frame = parent_frame * joint.child_frame.inverse();
        let axis = joint.child_frame.rotation * joint.axis.into_inner();
        let kind = match joint.kind {
            JointKind::Revolute => "hinge",
            JointKind::Prismatic => "slide",
        };
        let _ = write!(
            x,
            "<body name=\"{}\" {}><joint name=\"{}\" type=\"{kind}\" pos=\"{}\" axis=\"{}\" \
             damping=\"0\" armature=\"0\" frictionloss=\"0\" stiffness=\"0\" limited=\"false\"/>{}",
            Names::body(b),
            pose_attrs(&frame),
            Names::joint(j),
            v3(&joint.child_frame.translation.vector),
            v3(&axis),
            inertial(&sys.bodies[b], &sys.bodies[b].com),
        );
        for &k in &children[b] {
            body(sys, children, k, c, x);
        }
        x.push_str("</body>");
    }
    for &k in &children[0] {
        body(sys, &children, k, &c, &mut x);
    }
    x.push_str("</body></worldbody>");
    if settings.drive == JointDrive::Motor {
        x.push_str("<actuator>");
        for j in 0..sys.dof() {
            let _ = write!(
                x,
                "<velocity name=\"a{j}\" joint=\"{}\" kv=\"{}\" ctrllimited=\"false\" \
                 forcelimited=\"false\"/>",
                Names::joint(j),
                settings.kv
            );
        }
        x.push_str("</actuator>");
    }
    x.push_str("</mujoco>");
    x
}
