//! Robots as a run sees them: the robot a spec's `env` line names (a
//! built-in name or a robot file), read for the compiler and for the run's
//! settings, and the copy of its URDF and collision meshes a run folder keeps
//! in `robot/` so that a resume, a playback or an export years later uses the
//! robot the run was trained on, wherever the original files went.

use std::io;
use std::path::{Path, PathBuf};

use crate::RunError;
pub use pbrsc_env::EnvConfig;
use pbrsc_env::{EnvError, robot_file};
use pbrsc_lang::driver::{FsLoader, SourceLoader};
use pbrsc_schema::Schema;

/// The run folder's copy of the robot.
pub const ROBOT_DIR: &str = "robot";

/// Reads spec files from disk, and the robot files their `env` lines name.
pub struct RobotLoader;

impl SourceLoader for RobotLoader {
    fn load(&self, path: &Path) -> io::Result<String> {
        FsLoader.load(path)
    }

    fn identity(&self, path: &Path) -> PathBuf {
        FsLoader.identity(path)
    }

    fn robot(&self, path: &Path) -> Result<Schema, String> {
        // Reading the file builds its robot once, to check it; its schema is that robot's.
        robot_file::load_file_with_schema(path)
            .map(|(_, schema)| schema)
            .map_err(|e| crate::errors::chain(&e))
    }
}

/// The env settings of the robot file at `path`.
pub fn read_robot_file(path: &Path) -> Result<EnvConfig, RunError> {
    robot_file::load_file(path).map_err(RunError::from)
}

/// The copy of a robot a run keeps: its files (relative to the run folder)
/// read and renamed in memory, written only once the start has claimed them.
pub struct RobotCopy {
    files: Vec<(PathBuf, Vec<u8>)>,
    urdf: PathBuf,
}

impl RobotCopy {
    /// The robot's URDF and collision meshes as the run's `robot/` will hold
    /// them (the URDF's mesh names pointing at the copies); `None` for a
    /// built-in robot (no URDF file: pbrsc carries it).
    pub fn plan(env: &EnvConfig) -> Result<Option<RobotCopy>, RunError> {
        let Some(urdf) = env.robot.urdf.clone() else {
            return Ok(None);
        };
        let urdf = env.robot.locate(&urdf);
        let options = pbrsc_sim::urdf::LoadOptions {
            package_dirs: (env.robot.packages.iter())
                .map(|(name, dir)| (name.clone(), env.robot.locate(dir)))
                .collect(),
            ..Default::default()
        };
        let meshes =
            pbrsc_sim::urdf::collision_mesh_files(&urdf, &options).map_err(|e| RunError::Env {
                what: format!("{}: the robot's meshes", urdf.display()),
                source: Box::new(EnvError::Robot(e)),
            })?;
        let read = |path: &Path| {
            std::fs::read(path)
                .map_err(|e| RunError::io(format!("cannot read {}", path.display()), e))
        };
        let mut text = String::from_utf8(read(&urdf)?).map_err(|_| {
            RunError::io(
                format!("cannot read {}", urdf.display()),
                io::Error::other("it is not UTF-8"),
            )
        })?;
        let dir = Path::new(ROBOT_DIR);
        let mut files = Vec::new();
        for (i, (written, file)) in meshes.iter().enumerate() {
            let name = file
                .file_name()
                .map_or_else(|| format!("mesh{i}"), |n| n.to_string_lossy().into_owned());
            let copy = format!("meshes/{i:03}-{name}");
            files.push((dir.join(&copy), read(file)?));
            text = rename_mesh(&text, written, &copy);
        }
        let urdf_name = urdf
            .file_name()
            .map_or_else(|| "robot.urdf".into(), |n| n.to_string_lossy().into_owned());
        let urdf = dir.join(urdf_name);
        files.push((urdf.clone(), text.into_bytes()));
        Ok(Some(RobotCopy { files, urdf }))
    }

    /// The files the copy writes, relative to the run folder.
    pub fn claims(&self) -> Vec<PathBuf> {
        self.files.iter().map(|(path, _)| path.clone()).collect()
    }

    /// Writes the copy into the run folder `run` and points `env` at it,
    /// relative to the folder.
    pub fn write(&self, run: &Path, env: &mut EnvConfig) -> Result<(), RunError> {
        for (rel, bytes) in &self.files {
            let path = run.join(rel);
            if let Some(parent) = path.parent() {
                create(parent)?;
            }
            write(&path, bytes)?;
        }
        env.robot.urdf = Some(self.urdf.clone());
        env.robot.packages.clear();
        env.robot.base = Some(run.to_path_buf());
        Ok(())
    }
}

/// `text` with every `filename` attribute equal to `from` set to `to`.
fn rename_mesh(text: &str, from: &str, to: &str) -> String {
    let from_xml = escape(from);
    let mut out = text.to_string();
    for quote in ['"', '\''] {
        for (prefix, written) in [("filename=", from), ("filename=", from_xml.as_str())] {
            let old = format!("{prefix}{quote}{written}{quote}");
            let new = format!("{prefix}{quote}{}{quote}", escape(to));
            out = out.replace(&old, &new);
        }
    }
    out
}

/// The five XML escapes (a filename as an attribute may write them).
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

fn create(dir: &Path) -> Result<(), RunError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| RunError::io(format!("cannot create {}", dir.display()), e))
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), RunError> {
    pbrsc_files::write_atomic(path, bytes)
        .map_err(|e| RunError::io(format!("cannot write {}", path.display()), e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mesh_is_renamed_in_either_quote_and_nowhere_else() {
        let urdf = r#"<mesh filename="package://go2/meshes/calf.stl"/><mesh filename='package://go2/meshes/calf.stl'/><x a="package://go2/meshes/calf.stl"/>"#;
        let out = rename_mesh(urdf, "package://go2/meshes/calf.stl", "meshes/000-calf.stl");
        assert_eq!(
            out,
            r#"<mesh filename="meshes/000-calf.stl"/><mesh filename='meshes/000-calf.stl'/><x a="package://go2/meshes/calf.stl"/>"#
        );
    }
}
