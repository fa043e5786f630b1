//! Branching: a new run from the last checkpoint of a log, optionally with changed parameters
//! (`sim --from prepared.mcap --set contact.mu=0.5 --out mu0.5.mcap`). The parent's scene is
//! rebuilt from the TOML stored in its log (so static particle properties match), the state is
//! restored from its last checkpoint, and each change is recorded as a `ParameterChanged` event.

use std::path::{Path, PathBuf};

use shearcell_proto::{LogReader, ReadError, Topic, v1};

use crate::config::{ConfigError, SceneSpec, parse_scene};
use crate::engine::Simulation;
use crate::walls::Motion;

#[derive(Debug, thiserror::Error)]
pub enum BranchError {
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("{path}: {message}")]
    Log { path: PathBuf, message: String },
    #[error(transparent)]
    Scene(#[from] ConfigError),
    #[error("--set {0}")]
    Set(String),
}

/// What a branch starts from.
#[derive(Debug, Clone)]
pub struct Parent {
    pub path: PathBuf,
    pub scene: v1::Scene,
    pub checkpoint: v1::Checkpoint,
    /// The parent's own `--set` changes (and those it inherited), `KEY=VALUE` in order: a
    /// branch or resume of a branch applies them before its own, so a chain of runs keeps
    /// them (the stored scene TOML is the unchanged base).
    pub changes: Vec<String>,
    /// The parent's last run was a `--prepare-only` run (its run-started event says so): a
    /// resume of it stops when the preparation ends, as the run itself would have.
    pub prepare_only: bool,
}

/// Reads the scene and the last checkpoint of `path` (a cut-off log is fine).
pub fn read_parent(path: &Path) -> Result<Parent, BranchError> {
    let mut reader = LogReader::open(path)?.with_topics(&[Topic::Scene, Topic::Checkpoint, Topic::Events]);
    let (mut scene, mut checkpoint, mut changes, mut prepare_only) = (None, None, Vec::new(), false);
    while let Some(m) = reader.next_message()? {
        match m.topic {
            Topic::Scene => scene = Some(reader.decode::<v1::Scene>(&m)?),
            Topic::Checkpoint => checkpoint = Some(m),
            Topic::Events => match reader.decode::<v1::Event>(&m)?.kind {
                Some(v1::event::Kind::ParameterChanged(c)) => changes.push(format!("{}={}", c.path, c.new_value)),
                Some(v1::event::Kind::RunStarted(r)) => prepare_only = r.prepare_only,
                _ => {}
            },
            _ => {}
        }
    }
    let log_err = |message: &str| BranchError::Log { path: path.to_owned(), message: message.to_owned() };
    let scene = scene.ok_or_else(|| log_err("no /scene message: not a shearcell log"))?;
    let checkpoint = checkpoint.ok_or_else(|| log_err("no checkpoint to branch from"))?;
    let checkpoint = reader.decode::<v1::Checkpoint>(&checkpoint)?;
    Ok(Parent { path: path.to_owned(), scene, checkpoint, changes, prepare_only })
}

/// The parent's scene, parsed again from its stored TOML. Relative particle files resolve
/// against the folder of the parent's scene file.
pub fn parent_spec(parent: &Parent) -> Result<SceneSpec, BranchError> {
    let source = &parent.scene.scene_source;
    let base = if source.starts_with("preset:") {
        PathBuf::from(".")
    } else {
        Path::new(source).parent().map(Path::to_path_buf).unwrap_or_default()
    };
    Ok(parse_scene(&parent.scene.scene_toml, source, &base)?)
}

/// Keys `--set` understands.
pub const SETTABLE: [&str; 7] = [
    "contact.mu",
    "split_bottom.shear_time",
    "split_bottom.rotation_hz",
    "time.end",
    "output.states_every",
    "output.contacts_every",
    "time.dt_over_tc",
];

fn parse_non_negative(key: &str, value: &str) -> Result<f64, BranchError> {
    let v: f64 = value.parse().map_err(|_| BranchError::Set(format!("{key}={value}: `{value}` is not a number")))?;
    if !(v.is_finite() && v >= 0.0) {
        return Err(BranchError::Set(format!("{key}={value}: must be finite and >= 0")));
    }
    Ok(v)
}

/// Applies `KEY=VALUE` to `spec`; returns (key, old, new) for the event.
pub fn apply_set(spec: &mut SceneSpec, assignment: &str) -> Result<(String, String, String), BranchError> {
    let (key, value) = assignment.split_once('=').ok_or_else(|| {
        BranchError::Set(format!("`{assignment}`: expected KEY=VALUE, KEY one of {}", SETTABLE.join(", ")))
    })?;
    let (key, value) = (key.trim(), value.trim());
    let v = parse_non_negative(key, value)?;
    let no_cell = || BranchError::Set(format!("{key}: the scene has no [split_bottom] cell"));
    let old = match key {
        "contact.mu" => std::mem::replace(&mut spec.contact.mu, v),
        "split_bottom.shear_time" => {
            let sb = spec.split_bottom.as_mut().ok_or_else(no_cell)?;
            let old = std::mem::replace(&mut sb.shear_time, v);
            spec.end_time = sb.settle_max + v;
            old
        }
        "split_bottom.rotation_hz" => {
            std::mem::replace(&mut spec.split_bottom.as_mut().ok_or_else(no_cell)?.rotation_hz, v)
        }
        "time.end" => std::mem::replace(&mut spec.end_time, v),
        "output.states_every" => std::mem::replace(&mut spec.output.states_every, v),
        "output.contacts_every" => std::mem::replace(&mut spec.output.contacts_every, v),
        "time.dt_over_tc" => {
            if !(v > 0.0 && v <= 1.0) {
                return Err(BranchError::Set(format!("{key}={value}: must be in (0, 1]")));
            }
            match std::mem::replace(&mut spec.time_step, crate::config::TimeStep::FractionOfContactDuration(v)) {
                crate::config::TimeStep::FractionOfContactDuration(old) => old,
                // The parent gave dt in seconds: no old ratio to record.
                crate::config::TimeStep::Absolute(_) => f64::NAN,
            }
        }
        _ => return Err(BranchError::Set(format!("unknown key `{key}`; settable: {}", SETTABLE.join(", ")))),
    };
    if key == "contact.mu" && v > 0.0 && spec.contact.kt == 0.0 {
        return Err(BranchError::Set(format!("{key}={value}: needs contact.kt > 0")));
    }
    Ok((key.to_owned(), old.to_string(), v.to_string()))
}

/// Puts the branch's μ_p and rotation rate into a state restored from the parent's checkpoint,
/// which carries the parent's. A restored state keeps the checkpoint's friction and wall
/// rotation, so without this a `--set contact.mu` or `--set split_bottom.rotation_hz` on a
/// checkpoint taken while shearing (or in a scene without a preparation) was recorded in the
/// new log's scene and events but did not act. From a checkpoint of a split-bottom cell before
/// its shearing (settling, prepared) nothing is done here: the protocol switches both on when
/// the shearing starts. A value equal to the checkpoint's
/// is left alone, so that a branch without changes, and every resume, stays bit for bit.
pub fn apply_to_restored(sim: &mut Simulation, spec: &SceneSpec) {
    if spec.split_bottom.is_some() && sim.phase != crate::protocol::SHEAR {
        return;
    }
    if sim.law.tangential.mu.to_bits() != spec.contact.mu.to_bits() {
        sim.set_friction(spec.contact.mu);
    }
    if let Some(sb) = &spec.split_bottom {
        let omega = sb.omega();
        let differs = sim
            .walls
            .iter()
            .any(|w| matches!(w.motion, Motion::RotateZ { omega: o, .. } if o.to_bits() != omega.to_bits()));
        if differs {
            crate::scene::split_bottom::set_rotation(&mut sim.walls, omega);
            sim.sync_glued();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn set_changes_known_keys_and_rejects_others() {
        let text = crate::scene::embedded("demo").unwrap();
        let mut spec = parse_scene(text, "demo", Path::new(".")).unwrap();
        let (k, old, new) = apply_set(&mut spec, "contact.mu=0.2").unwrap();
        assert_eq!((k.as_str(), old.as_str(), new.as_str()), ("contact.mu", "0.5", "0.2"));
        assert_eq!(spec.contact.mu, 0.2);
        assert!(apply_set(&mut spec, "contact.mu=-1").unwrap_err().to_string().contains(">= 0"));
        assert!(apply_set(&mut spec, "contact.kn=5").unwrap_err().to_string().contains("unknown key `contact.kn`"));
        assert!(apply_set(&mut spec, "mu").unwrap_err().to_string().contains("KEY=VALUE"));
        let (_, old, _) = apply_set(&mut spec, "time.dt_over_tc=0.005").unwrap();
        assert_eq!(old, "0.02");
        assert!(matches!(spec.time_step, crate::config::TimeStep::FractionOfContactDuration(f) if f == 0.005));
        assert!(apply_set(&mut spec, "time.dt_over_tc=2").unwrap_err().to_string().contains("(0, 1]"));
        let (_, old, _) = apply_set(&mut spec, "output.contacts_every=0.02").unwrap();
        assert_eq!(old, "0.1");
        assert_eq!(spec.output.contacts_every, 0.02);
    }
}
