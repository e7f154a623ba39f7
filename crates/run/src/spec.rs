//! The spec a run trains on, kept inside the run folder: copies of every
//! file it read, the variant, and the program's fingerprint. A run resumed,
//! played or reported later compiles these copies, never the files in
//! `specs/` (which may have changed since), and checks the fingerprint.

use serde::{Deserialize, Serialize};
use std::path::{Component, Path, PathBuf};

use super::RunError;
use pbrsc_lang::Shaping;
use pbrsc_lang::driver::{
    Alias, CompileOptions, Compiled, MemoryLoader, SourceLoader, WeightScale, compile_with,
};

/// `spec/manifest.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecRecord {
    /// The spec's path as it was given (the root of its includes).
    pub main: PathBuf,
    /// The `--shaping` override, if any (`direct`, `potential`, `off`).
    pub shaping: Option<String>,
    /// `Program::fingerprint` of the compiled variant.
    pub fingerprint: String,
    /// The `--weight NAME=SCALE` factors the run was compiled with.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub weight_scales: Vec<WeightScale>,
    pub files: Vec<SpecFile>,
    /// Includes that named an already read file by another path (a
    /// symbolic link): the reload reads them as that file again.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub aliases: Vec<Alias>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SpecFile {
    /// The path the compiler read it from.
    pub path: PathBuf,
    /// Its copy, relative to `spec/`.
    pub copy: PathBuf,
}

/// Where a source file's copy goes: its path relative to the main spec's
/// directory when it lies below it (and is not the manifest's name), else a
/// numbered name.
fn copy_name(main_dir: &Path, path: &Path, index: usize) -> PathBuf {
    if let Ok(rel) = path.strip_prefix(main_dir)
        && rel.components().all(|c| matches!(c, Component::Normal(_)))
        && rel != Path::new(MANIFEST)
        && !rel.starts_with("outside")
    {
        return rel.to_path_buf();
    }
    let file = path.file_name().map_or_else(
        || "spec.reward".into(),
        |n| n.to_string_lossy().into_owned(),
    );
    PathBuf::from("outside").join(format!("{index}-{file}"))
}

const MANIFEST: &str = "manifest.json";

/// Where each of the spec's files is copied, relative to `spec/`, in the
/// order of `compiled.sources`.
pub fn spec_copies(compiled: &Compiled) -> Vec<PathBuf> {
    let mut main: Option<PathBuf> = None;
    let mut copies = Vec::new();
    for (index, (_, source)) in compiled.sources.iter().enumerate() {
        let main_dir = main
            .as_ref()
            .and_then(|m| m.parent().map(Path::to_path_buf))
            .unwrap_or_else(|| source.dir().to_path_buf());
        copies.push(copy_name(&main_dir, &source.path, index));
        main.get_or_insert_with(|| source.path.clone());
    }
    copies
}

/// Writes the spec's files and manifest into `dir`.
pub fn save_spec(
    dir: &Path,
    compiled: &Compiled,
    shaping: Option<Shaping>,
) -> Result<SpecRecord, RunError> {
    let mut files = Vec::new();
    let mut main = None;
    let copies = spec_copies(compiled);
    for ((_, source), copy) in compiled.sources.iter().zip(copies) {
        let target = dir.join(&copy);
        if let Some(parent) = target.parent() {
            std::fs::create_dir_all(parent)
                .map_err(|e| RunError::io(format!("cannot create {}", parent.display()), e))?;
        }
        pbrsc_files::write_atomic(&target, source.text.as_bytes())
            .map_err(|e| RunError::io(format!("cannot write {}", target.display()), e))?;
        main.get_or_insert_with(|| source.path.clone());
        files.push(SpecFile {
            path: source.path.clone(),
            copy,
        });
    }
    let record = SpecRecord {
        main: main
            .ok_or_else(|| RunError::SpecCopy("the compiled spec has no source file".into()))?,
        shaping: shaping.map(|s| s.keyword().to_string()),
        fingerprint: compiled.program.fingerprint(),
        weight_scales: compiled.options.weight_scales.clone(),
        files,
        aliases: compiled.aliases.clone(),
    };
    let json = serde_json::to_string_pretty(&record).expect("a manifest serialises");
    let manifest = dir.join(MANIFEST);
    pbrsc_files::write_atomic(&manifest, json.as_bytes())
        .map_err(|e| RunError::io(format!("cannot write {}", manifest.display()), e))?;
    Ok(record)
}

/// A spec copy or manifest, bounded as every input is.
fn read_text(path: &Path) -> Result<String, RunError> {
    pbrsc_files::read_text(path, pbrsc_files::TEXT_LIMIT, "a spec file")
        .map_err(|e| RunError::io(format!("cannot read {}", path.display()), e.into()))
}

/// The run's spec copies, and the schema of the run's robot for the robot
/// file the `env` line names (the run's copy stands for it).
struct CopiesLoader {
    files: MemoryLoader,
    robot: Option<pbrsc_schema::Schema>,
}

impl SourceLoader for CopiesLoader {
    fn load(&self, path: &Path) -> std::io::Result<String> {
        self.files.load(path)
    }

    fn identity(&self, path: &Path) -> PathBuf {
        self.files.identity(path)
    }

    fn robot(&self, path: &Path) -> Result<pbrsc_schema::Schema, String> {
        self.robot.clone().ok_or_else(|| {
            format!(
                "{}: the run was trained on a built-in robot, not on a robot file",
                path.display()
            )
        })
    }
}

/// Compiles the copies in `dir` and checks they give the recorded program;
/// `robot` is the schema of the run's robot when it came from a robot file.
pub fn load_spec(
    dir: &Path,
    robot: Option<pbrsc_schema::Schema>,
) -> Result<(Compiled, SpecRecord), RunError> {
    let manifest = dir.join(MANIFEST);
    let text = read_text(&manifest)?;
    let record: SpecRecord = serde_json::from_str(&text).map_err(|source| RunError::Json {
        what: format!("{} is not a spec manifest", manifest.display()),
        source,
    })?;
    let mut loader = MemoryLoader::default();
    for file in &record.files {
        let copy = dir.join(&file.copy);
        loader = loader.with(file.path.clone(), read_text(&copy)?);
    }
    for alias in &record.aliases {
        loader = loader.with_alias(alias.path.clone(), alias.file.clone());
    }
    let shaping = match record.shaping.as_deref() {
        None => None,
        Some(name) => Some(Shaping::from_keyword(name).ok_or_else(|| {
            RunError::SpecCopy(format!("{}: unknown shaping `{name}`", manifest.display()))
        })?),
    };
    let loader = CopiesLoader {
        files: loader,
        robot,
    };
    let compiled = compile_with(
        &loader,
        &record.main,
        &CompileOptions {
            shaping,
            weight_scales: record.weight_scales.clone(),
        },
    )
    .map_err(|failure| {
        RunError::SpecCopy(format!(
            "the run's spec no longer compiles:\n{}",
            failure.render_plain()
        ))
    })?;
    let fingerprint = compiled.program.fingerprint();
    if fingerprint != record.fingerprint {
        return Err(RunError::SpecCopy(format!(
            "the run's spec compiles to program {fingerprint}, but the run was trained on {}; \
             its copies in {} were changed",
            record.fingerprint,
            dir.display()
        )));
    }
    Ok((compiled, record))
}
