//! A scenario's fields as `--set` addresses them, for the commands that set fields by program
//! (a sweep's `--vary`, its random initial configurations): what kind of number a field holds,
//! its value, its unit, and the fields of the joints' initial coordinates. Read from the
//! scenario's own text with every default written out, so a field is found exactly where
//! `--set` would put it.

use super::format::RawScenario;
use super::overrides::{kind, segments, Override};
use super::Scenario;
use crate::model::JointKind;
use serde::Deserialize;

/// What kind of number a field holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NumberKind {
    /// A whole number (counts, delays in samples): only whole values may be set.
    Integer,
    /// A real number.
    Real,
}

/// A number field of a scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct NumberField {
    /// Its path, written canonically: array indices in brackets (`robot[0].link[1].mass`).
    pub path: String,
    /// Whole or real.
    pub kind: NumberKind,
    /// Its value in the scenario, written or defaulted; `None` for an optional field left
    /// out (e.g. `robot[0].communication_delay`).
    pub value: Option<f64>,
    /// Its unit as the scenario format documents it; `None` for counts and ratios.
    pub unit: Option<&'static str>,
}

/// The field of one joint's initial coordinate.
#[derive(Debug, Clone, PartialEq)]
pub struct CoordinateField {
    /// `robot[r].link[l].angle_deg` (revolute) or `robot[r].link[l].offset` (prismatic);
    /// `robot[r].angles_deg.<joint>` (\[deg\] or \[m\] by the joint's kind) for a URDF robot.
    pub path: String,
    /// The joint's kind (its coordinate's unit is `kind.user_unit()`).
    pub kind: JointKind,
    /// The coordinate as the scenario gives it (\[deg\] or \[m\]; 0 when left out).
    pub written: f64,
}

/// A field path written canonically: `robot.0.link.1.mass` and `robot[0].link[1].mass` both
/// give `robot[0].link[1].mass`.
pub fn canonical_path(path: &str) -> Result<String, String> {
    Ok(canonical(&segments(path.trim())?))
}

fn canonical(segments: &[String]) -> String {
    let mut out = String::new();
    for s in segments {
        if s.parse::<usize>().is_ok() {
            out.push_str(&format!("[{s}]"));
        } else {
            if !out.is_empty() {
                out.push('.');
            }
            out.push_str(s);
        }
    }
    out
}

/// The unit of a field, by its name, as `format.rs` documents it.
fn unit_of(name: &str) -> Option<&'static str> {
    Some(match name {
        "mass" => "kg",
        "ixx" | "iyy" | "izz" | "ixy" | "ixz" | "iyz" => "kg m^2",
        "com" | "size" | "position" | "child_position" | "box_center" | "translation" | "point"
        | "offset" => "m",
        "rpy_deg" | "child_rpy_deg" | "angle_deg" | "rotation_deg" => "deg",
        "duration" | "hold" | "period" => "s",
        "gain" | "null_gain" | "motor_gain" => "1/s",
        "computation_delay" | "communication_delay" => "samples",
        _ => return None,
    })
}

impl Scenario {
    /// The scenario as the raw format reads it, every default written out: the table `--set`
    /// overrides are applied to.
    fn raw_table(&self) -> Result<(RawScenario, toml::Table), String> {
        let raw: RawScenario =
            toml::from_str(&self.source).map_err(|e| format!("re-reading the scenario: {e}"))?;
        let table =
            toml::Table::try_from(&raw).map_err(|e| format!("re-reading the scenario: {e}"))?;
        Ok((raw, table))
    }

    /// The number field at `path` (any path `--set` accepts). An error says why it is not one:
    /// unknown, not a number, an index out of range.
    pub fn number_field(&self, path: &str) -> Result<NumberField, String> {
        let segs = segments(path.trim())?;
        let canonical = canonical(&segs);
        let unit = segs
            .iter()
            .rev()
            .find(|s| s.parse::<usize>().is_err())
            .and_then(|s| unit_of(s));
        let (_, table) = self.raw_table()?;
        let field = |kind, value| {
            Ok(NumberField {
                path: canonical.clone(),
                kind,
                value,
                unit,
            })
        };
        match lookup(&table, &segs)? {
            Some(toml::Value::Integer(i)) => field(NumberKind::Integer, Some(*i as f64)),
            Some(toml::Value::Float(x)) => field(NumberKind::Real, Some(*x)),
            // A count that is "auto" until a number is put there (`engine.substeps`).
            Some(toml::Value::String(s)) if s == "auto" => field(NumberKind::Integer, None),
            Some(v) => Err(format!("holds {}, not a number", kind(v))),
            // An optional field left out, or no field at all: the format itself says which,
            // and what it takes, when a typed number (a float, then an integer) is put there;
            // a list of the optional fields kept beside the format would drift from it.
            None => {
                let probe = |x: f64, whole: bool| -> Result<(), String> {
                    let mut t = table.clone();
                    Override::number(&canonical, x, whole, &x.to_string())
                        .and_then(|o| o.apply(&mut t))
                        .map_err(|e| e.to_string())?;
                    RawScenario::deserialize(toml::Value::Table(t))
                        .map(|_| ())
                        .map_err(|e| e.to_string().trim().to_string())
                };
                match probe(0.5, false) {
                    Ok(()) => field(NumberKind::Real, None),
                    Err(real) => match probe(1.0, true) {
                        Ok(()) => field(NumberKind::Integer, None),
                        Err(_) => Err(not_a_number(&real)),
                    },
                }
            }
        }
    }

    /// The field of every joint's initial coordinate, in the order of the joints (robot by
    /// robot, each from the object outwards).
    pub fn coordinate_fields(&self) -> Result<Vec<CoordinateField>, String> {
        let (raw, _) = self.raw_table()?;
        let mut out = Vec::new();
        for (r, robot) in raw.robots.iter().enumerate() {
            if robot.urdf.is_some() {
                out.extend(self.urdf_coordinate_fields(r, robot)?);
                continue;
            }
            for (l, link) in robot.links.iter().enumerate() {
                let key = link.joint.coordinate_key();
                let written = link.written_coordinate();
                out.push(CoordinateField {
                    path: format!("robot[{r}].link[{l}].{key}"),
                    kind: link.joint,
                    written: written.unwrap_or(0.0),
                });
            }
        }
        Ok(out)
    }

    /// The initial-coordinate fields of URDF robot `r`: `robot[r].angles_deg.<joint>` for each
    /// of its movable, unlocked joints, in the order of its coordinates (from the object
    /// outwards), whether the scenario names the joint or leaves it at the URDF's zero.
    fn urdf_coordinate_fields(
        &self,
        r: usize,
        robot: &super::format::RawRobot,
    ) -> Result<Vec<CoordinateField>, String> {
        let built = self
            .system
            .robots
            .iter()
            .find(|b| b.name == robot.name)
            .ok_or_else(|| format!("robot '{}' is not in the built system", robot.name))?;
        let prefix = format!("{}/", robot.name);
        built
            .joints
            .iter()
            .map(|&j| {
                let joint = &self.system.joints[j];
                let name = joint.name.strip_prefix(&prefix).unwrap_or(&joint.name);
                let path = format!("robot[{r}].angles_deg.{name}");
                // A joint name `--set` would read as something else (a dot, a bracket, a
                // number) cannot be addressed as a field.
                let expected = ["robot", &r.to_string(), "angles_deg", name].map(String::from);
                if segments(&path).ok().as_deref() != Some(&expected[..]) {
                    return Err(format!(
                        "joint '{name}' of robot '{}': its name cannot be written as a field \
                         path (robot[{r}].angles_deg.<joint>)",
                        robot.name
                    ));
                }
                Ok(CoordinateField {
                    path,
                    kind: joint.kind,
                    written: robot.angles_deg.get(name).copied().unwrap_or(0.0),
                })
            })
            .collect()
    }
}

/// Why a field the format reads is not a number, from what the format said when a number was
/// put there (on one line, without the probing value).
fn not_a_number(said: &str) -> String {
    let said = said.split_whitespace().collect::<Vec<_>>().join(" ");
    match said.split_once(", expected ") {
        Some((_, expected)) if said.starts_with("invalid type") => {
            let expected = expected.split(" in `").next().unwrap_or(expected);
            format!("holds {expected}, not a number")
        }
        _ => format!("not a number field of the scenario: {said}"),
    }
}

/// The value at `segments` in `table`; `None` when the last table on the way has no such key.
fn lookup<'a>(
    table: &'a toml::Table,
    segments: &[String],
) -> Result<Option<&'a toml::Value>, String> {
    let Some(mut cur) = table.get(&segments[0]) else {
        return Ok(None);
    };
    for seg in &segments[1..] {
        cur = match cur {
            toml::Value::Table(t) => match t.get(seg) {
                Some(v) => v,
                None => return Ok(None),
            },
            toml::Value::Array(a) => {
                let idx: usize = seg
                    .parse()
                    .map_err(|_| format!("'{seg}' indexes an array: it must be a number"))?;
                a.get(idx)
                    .ok_or_else(|| format!("index {idx} out of range (array has {})", a.len()))?
            }
            _ => return Err(format!("'{seg}' is inside a value that is not a table")),
        };
    }
    Ok(Some(cur))
}
