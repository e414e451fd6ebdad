//! `--set FIELD=VALUE`: overrides applied to the scenario as a TOML table, with every default
//! written out, before it is read again; so an override is checked by exactly the rules a file
//! is, and a defaulted field can be set as well as a written one (`rpy_deg[2]=90`).

use super::ScenarioError;

/// What kind of TOML value a field holds, in words: for the rule that an override keeps a
/// field's kind, and for the messages about a field's value.
pub(super) fn kind(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) | toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "true or false",
        toml::Value::Datetime(_) => "a date",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// The value of `VALUE`: a TOML value on one line, or a bare word read as a string.
fn parse_value(value: &str) -> Result<toml::Value, String> {
    if value.contains(['\n', '\r']) {
        return Err("a value must be on one line".into());
    }
    match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) if t.len() == 1 => Ok(t.remove("v").unwrap_or(toml::Value::String(value.into()))),
        Ok(_) => Err("the value must be one TOML value".into()),
        Err(_) => Ok(toml::Value::String(value.trim().to_string())),
    }
}

/// Puts `value` in `slot`, which holds the field's current value (written or defaulted): the
/// field keeps its kind (a number stays a number, a table cannot be replaced by anything,
/// not even another table: set its fields one by one), but for a count that may be `"auto"`.
fn assign(slot: &mut toml::Value, value: toml::Value, path: &str) -> Result<(), String> {
    let ok = match (&*slot, &value) {
        (toml::Value::Table(_), _) => {
            return Err(format!(
                "'{path}' is a table: set its fields (e.g. {path}.FIELD=...), not the whole"
            ))
        }
        (toml::Value::Float(_), toml::Value::Integer(i)) => {
            *slot = toml::Value::Float(*i as f64);
            return Ok(());
        }
        // A count that may also be "auto" (`engine.substeps`, `mujoco.substeps`): the word and
        // a number take each other's place; the field's own rules judge the value.
        (toml::Value::Integer(_), toml::Value::String(w))
        | (toml::Value::String(w), toml::Value::Integer(_))
            if w == "auto" || matches!(&*slot, toml::Value::String(s) if s == "auto") =>
        {
            true
        }
        (a, b) => kind(a) == kind(b),
    };
    if !ok {
        return Err(format!(
            "'{path}' holds {}, not {}",
            kind(slot),
            kind(&value)
        ));
    }
    *slot = value;
    Ok(())
}

/// The segments of a field path: `robot[0].link[1].mass` and `robot.0.link.1.mass` both give
/// `robot`, `0`, `link`, `1`, `mass`.
pub(crate) fn segments(path: &str) -> Result<Vec<String>, String> {
    let mut segments = Vec::new();
    for part in path.split('.') {
        match part.split_once('[') {
            Some((key, rest)) => {
                segments.push(key.to_string());
                for idx in rest.split('[') {
                    segments.push(idx.trim_end_matches(']').to_string());
                }
            }
            None => segments.push(part.to_string()),
        }
    }
    if segments.iter().any(|s| s.is_empty()) {
        return Err(format!("malformed field path '{path}'"));
    }
    Ok(segments)
}

/// Refuses `robot[i].link[k]...` on a URDF robot, which has no `[[robot.link]]` array (its
/// links are in its file), pointing at the fields that do set a URDF link's mass properties.
fn urdf_link_path(table: &toml::Table, segments: &[String]) -> Result<(), String> {
    let [robot, i, link, rest @ ..] = segments else {
        return Ok(());
    };
    if robot != "robot" || link != "link" {
        return Ok(());
    }
    let entry = i
        .parse::<usize>()
        .ok()
        .and_then(|i| table.get("robot")?.as_array()?.get(i)?.as_table());
    let Some(urdf) = entry.and_then(|e| e.get("urdf")).and_then(|u| u.as_str()) else {
        return Ok(());
    };
    let field = match rest {
        [_, field, ..] => field.as_str(),
        _ => "mass",
    };
    Err(format!(
        "robot[{i}] is a URDF robot (urdf = \"{urdf}\"): it has no [[robot.link]] entries, its \
         links are the file's. Set a URDF link's mass, com or inertia with \
         robot[{i}].links.<urdf link name>.{field} (e.g. robot[{i}].links.base_link.mass=500), \
         or add a spacecraft bus to the URDF root's body with robot[{i}].bus.mass, .com and \
         .inertia"
    ))
}

/// One `FIELD=VALUE`, parsed: the field's path segments and the TOML value to put there. Made
/// once (at the command line, or by a sweep for each of its variants) and applied to the
/// scenario's table with every default written out.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The assignment as written (`robot[0].link[1].mass=90`): what errors and tables show.
    assignment: String,
    /// The field path as written.
    path: String,
    segments: Vec<String>,
    value: toml::Value,
}

impl Override {
    /// Parses `FIELD=VALUE`. `FIELD` is a dotted path whose segments may index arrays
    /// (`robot[0].link[1].mass` or `robot.0.link.1.mass`); `VALUE` is a TOML value on one
    /// line, or a bare word read as a string.
    pub fn parse(assignment: &str) -> Result<Override, ScenarioError> {
        let err = |message: String| ScenarioError::Override {
            assignment: assignment.to_string(),
            message,
        };
        let (path, value) = assignment
            .split_once('=')
            .ok_or_else(|| err("expected FIELD=VALUE".into()))?;
        let path = path.trim();
        Ok(Override {
            assignment: assignment.to_string(),
            path: path.to_string(),
            value: parse_value(value).map_err(err)?,
            segments: segments(path).map_err(err)?,
        })
    }

    /// A number put in the field at `path` (any path `--set` accepts): a whole number as a
    /// TOML integer, anything else as a float; written as `text` (what the assignment shows).
    pub fn number(path: &str, x: f64, whole: bool, text: &str) -> Result<Override, ScenarioError> {
        let assignment = format!("{path}={text}");
        let segments = segments(path).map_err(|message| ScenarioError::Override {
            assignment: assignment.clone(),
            message,
        })?;
        Ok(Override {
            assignment,
            path: path.to_string(),
            segments,
            value: if whole {
                toml::Value::Integer(x as i64)
            } else {
                toml::Value::Float(x)
            },
        })
    }

    /// The assignment as written.
    pub fn assignment(&self) -> &str {
        &self.assignment
    }

    /// Applies it to a scenario's TOML table: a field that is absent (an optional one) is
    /// added; a present one keeps its kind.
    pub fn apply(&self, table: &mut toml::Table) -> Result<(), ScenarioError> {
        let err = |message: String| ScenarioError::Override {
            assignment: self.assignment.clone(),
            message,
        };
        let (path, segments, value) = (self.path.as_str(), &self.segments, self.value.clone());
        put(table, path, segments, value).map_err(err)
    }
}

impl std::fmt::Display for Override {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.assignment)
    }
}

/// Applies `FIELD=VALUE` to a scenario's TOML table ([`Override::parse`], then
/// [`Override::apply`]).
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> Result<(), ScenarioError> {
    Override::parse(assignment)?.apply(table)
}

/// Puts `value` at `segments` (the path `path`) in `table`.
fn put(
    table: &mut toml::Table,
    path: &str,
    segments: &[String],
    value: toml::Value,
) -> Result<(), String> {
    urdf_link_path(table, segments)?;
    let last = segments.len() - 1;
    let mut cur: &mut toml::Value = match table.get_mut(&segments[0]) {
        Some(v) => v,
        None if last == 0 => {
            table.insert(segments[0].clone(), value);
            return Ok(());
        }
        None => table
            .entry(segments[0].clone())
            .or_insert_with(|| toml::Value::Table(toml::Table::new())),
    };
    if last == 0 {
        return assign(cur, value, path);
    }
    for (i, seg) in segments.iter().enumerate().skip(1) {
        let next: &mut toml::Value = match cur {
            toml::Value::Table(t) => {
                if i == last {
                    return match t.get_mut(seg) {
                        Some(slot) => assign(slot, value, path),
                        None => {
                            t.insert(seg.clone(), value);
                            Ok(())
                        }
                    };
                }
                if !t.contains_key(seg) && segments[i + 1].parse::<usize>().is_ok() {
                    return Err(format!(
                        "'{seg}' is not in the scenario, and '{}' would index it as an array: \
                         only an array that is there can be indexed",
                        segments[i + 1]
                    ));
                }
                t.entry(seg.clone())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            }
            toml::Value::Array(a) => {
                let idx: usize = seg
                    .parse()
                    .map_err(|_| format!("'{seg}' indexes an array: it must be a number"))?;
                let len = a.len();
                let slot = a
                    .get_mut(idx)
                    .ok_or_else(|| format!("index {idx} out of range (array has {len})"))?;
                if i == last {
                    return assign(slot, value, path);
                }
                slot
            }
            _ => return Err(format!("'{seg}' is inside a value that is not a table")),
        };
        cur = next;
    }
    Ok(())
}
