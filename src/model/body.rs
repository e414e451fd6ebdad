//! Rigid bodies: mass properties, what a viewer shows of them, and the physical rules a body
//! must obey.

use super::limits::{check_magnitude, MAX_INERTIA, MAX_LENGTH, MAX_MASS, MIN_MASS};
use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Vector3};
use std::path::{Path, PathBuf};

/// A geometric primitive shown for a body in viewers (the engine has no colliders: the robots
/// float in zero gravity and never touch).
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A box with the given full edge lengths \[m\].
    Box {
        /// Full edge lengths along the visual's axes \[m\].
        size: Vector3<f64>,
    },
    /// A cylinder along the visual's z axis.
    Cylinder {
        /// Radius \[m\].
        radius: f64,
        /// Length \[m\].
        length: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius \[m\].
        radius: f64,
    },
    /// A capsule along the visual's z axis: a cylinder of `length` capped by two half spheres
    /// (URDF 1.2's `<capsule>`; its length is that of the cylindrical part).
    Capsule {
        /// Radius \[m\].
        radius: f64,
        /// Length of the cylindrical part \[m\].
        length: f64,
    },
    /// A mesh file (STL, glTF, COLLADA, OBJ), drawn as it is in the file, in the visual's frame,
    /// scaled along its axes. The path is kept as the model was given it; whoever draws the
    /// mesh reads the file.
    Mesh {
        /// The mesh file.
        path: PathBuf,
        /// Scale along the mesh's axes (1 1 1 keeps the file's units).
        scale: Vector3<f64>,
    },
}

/// The media type of a mesh file a viewer can take embedded (Foxglove's `ModelPrimitive`), by
/// its extension: STL, binary and JSON glTF, COLLADA, OBJ; `None` for anything else.
pub fn mesh_media_type(path: &Path) -> Option<&'static str> {
    let ext = path.extension()?.to_str()?.to_ascii_lowercase();
    Some(match ext.as_str() {
        "stl" => "model/stl",
        "glb" => "model/gltf-binary",
        "gltf" => "model/gltf+json",
        "dae" => "model/vnd.collada+xml",
        "obj" => "model/obj",
        _ => return None,
    })
}

/// One visual of a body: a shape placed in the body frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Visual {
    /// Pose of the shape's frame in the body frame.
    pub pose: Isometry3<f64>,
    /// The shape.
    pub shape: Shape,
}

impl Visual {
    /// A box of `size` centred at `center` in the body frame, aligned with the body axes.
    pub fn cuboid(size: Vector3<f64>, center: Vector3<f64>) -> Self {
        Self {
            pose: Isometry3::translation(center.x, center.y, center.z),
            shape: Shape::Box { size },
        }
    }
}

/// One rigid body.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Unique name.
    pub name: String,
    /// Mass \[kg\], strictly positive; or exactly 0 for a massless link (a frame such as a URDF
    /// `world` or `tool0` left on its own by a moving joint), whose inertia is then zero too.
    pub mass: f64,
    /// Centre of mass in the body frame \[m\].
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, in body axes \[kg m^2\]; symmetric positive
    /// definite and satisfying the triangle inequality on its principal moments.
    pub inertia: Matrix3<f64>,
    /// What a viewer draws.
    pub visuals: Vec<Visual>,
}

impl Body {
    /// Whether this is a massless body: mass exactly 0 and inertia exactly zero.
    pub fn is_massless(&self) -> bool {
        self.mass == 0.0 && self.inertia == Matrix3::zeros()
    }
}

/// Checks the physical rules for one body; returns the sub-field (`mass`, `com`, `inertia`,
/// `visual`) and the rule broken: positive finite mass, finite centre of mass, inertia
/// symmetric positive definite with principal moments obeying the triangle inequality
/// (`I1 <= I2 + I3` and permutations, which every real mass distribution obeys), visuals of
/// finite positive size.
///
/// One exception: a *massless* body, mass exactly 0 and inertia exactly zero (a frame with
/// nothing in it, such as a URDF `world` root left at a free end). It moves with its joint and
/// carries no momentum, so that joint's column of J* is zero; [`Body::is_massless`].
pub fn validate_body(body: &Body) -> Result<(), (&'static str, String)> {
    if body.is_massless() {
        if !body.com.iter().all(|x| x.is_finite()) {
            return Err(("com", "centre of mass must be finite".into()));
        }
        return validate_visuals(body);
    }
    if body.mass == 0.0 {
        return Err((
            "mass",
            "a body with rotational inertia needs mass > 0 kg (a URDF link with <mass> 0 and its \
             <inertia> kept by placeholder_inertia = \"keep\" must merge into a body with mass; \
             \"drop\" reads it as massless)"
                .into(),
        ));
    }
    if !body.mass.is_finite() || body.mass <= 0.0 {
        return Err((
            "mass",
            format!("mass must be finite and > 0 kg, got {}", body.mass),
        ));
    }
    if !(MIN_MASS..=MAX_MASS).contains(&body.mass) {
        return Err((
            "mass",
            format!(
                "mass {:e} kg is outside [{MIN_MASS:e}, {MAX_MASS:e}] kg, the range the harness \
                 carries through H_s and J* without overflow or loss of rank",
                body.mass
            ),
        ));
    }
    check_magnitude(body.com.as_slice(), MAX_LENGTH, "m")
        .map_err(|rule| ("com", format!("centre of mass {rule}")))?;
    validate_inertia(&body.inertia).map_err(|rule| ("inertia", rule))?;
    validate_visuals(body)
}

/// Visuals of finite positive size at finite poses.
fn validate_visuals(body: &Body) -> Result<(), (&'static str, String)> {
    for v in &body.visuals {
        check_magnitude(v.pose.translation.vector.as_slice(), MAX_LENGTH, "m")
            .map_err(|rule| ("size", format!("display shape position {rule}")))?;
        let positive = |x: f64| x.is_finite() && x > 0.0 && x <= MAX_LENGTH;
        let ok = match &v.shape {
            Shape::Box { size } => size.iter().all(|&x| positive(x)),
            Shape::Cylinder { radius, length } => positive(*radius) && positive(*length),
            Shape::Sphere { radius } => positive(*radius),
            Shape::Capsule { radius, length } => {
                positive(*radius) && length.is_finite() && *length >= 0.0
            }
            Shape::Mesh { scale, .. } => {
                if !scale.iter().all(|&x| x.is_finite() && x != 0.0) {
                    return Err((
                        "size",
                        format!("mesh scale must be finite and non-zero, got {scale:?}"),
                    ));
                }
                true
            }
        };
        if !ok {
            return Err((
                "size",
                format!("display box edges must be finite, > 0 m and <= {MAX_LENGTH:e} m"),
            ));
        }
    }
    Ok(())
}

/// Checks that an inertia tensor is physically possible for a body of the model (positive
/// definite, see [`validate_body`]); returns the broken rule in words.
pub fn validate_inertia(i: &Matrix3<f64>) -> Result<(), String> {
    check_inertia(i, false)
}

/// Checks that an inertia tensor is physically possible for a part of a body: positive
/// semi-definite (a point mass has a zero tensor, a thin rod one zero principal moment), with
/// the bounds, symmetry and triangle inequality of [`validate_inertia`]. A URDF link is such a
/// part: one on a fixed joint is merged into the body it hangs on, and the merged body must be
/// positive definite. A principal moment down to `-1e-12` of the tensor's largest entry counts
/// as zero: the eigen-decomposition is backward stable to about 1e-15 of that size, so a
/// tensor written as a point mass's or a rod's is never refused for its round-off.
pub fn validate_part_inertia(i: &Matrix3<f64>) -> Result<(), String> {
    check_inertia(i, true)
}

fn check_inertia(i: &Matrix3<f64>, semidefinite: bool) -> Result<(), String> {
    if !i.iter().all(|x| x.is_finite()) {
        return Err("inertia must be finite".into());
    }
    // Bounded before the eigen-decomposition, which squares the entries: a 1e200 tensor would
    // overflow to NaN there and no comparison below would fire.
    check_magnitude(i.as_slice(), MAX_INERTIA, "kg m^2").map_err(|r| format!("inertia {r}"))?;
    let scale = i.abs().max().max(f64::MIN_POSITIVE);
    if (i - i.transpose()).abs().max() > 1e-9 * scale {
        return Err("inertia must be symmetric".into());
    }
    let eig = SymmetricEigen::new(0.5 * (i + i.transpose())).eigenvalues;
    if semidefinite {
        if eig.iter().any(|&l| l < -1e-12 * scale) {
            return Err(format!(
                "inertia must be positive semi-definite, principal moments are ({:.6e}, {:.6e}, \
                 {:.6e}) kg m^2",
                eig[0], eig[1], eig[2]
            ));
        }
    } else if eig.iter().any(|&l| l <= 0.0) {
        return Err(format!(
            "inertia must be positive definite, principal moments are ({:.6}, {:.6}, {:.6}) kg m^2 \
             (a point mass or a thin rod is physical as a part merged into a body by a fixed \
             joint, not as a body of its own)",
            eig[0], eig[1], eig[2]
        ));
    }
    for k in 0..3 {
        let (a, b, c) = (eig[k], eig[(k + 1) % 3], eig[(k + 2) % 3]);
        if a > (b + c) * (1.0 + 1e-9) {
            return Err(format!(
                "principal moments ({:.6}, {:.6}, {:.6}) kg m^2 violate the triangle inequality \
                 ({a:.6} > {b:.6} + {c:.6}): no mass distribution has this inertia",
                eig[0], eig[1], eig[2]
            ));
        }
    }
    Ok(())
}
