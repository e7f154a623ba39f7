//! The driver: from a spec file (and the files it includes) to a program, in one call.
//!
//! ```text
//!  file ─ load + parse (includes, depth first) ─▶ items ─ check ─▶ CheckedSpec ─ ir::lower ─▶ Program
//! ```
//!
//! Includes resolve relative to the including file and are read once each
//! (a file included twice, as in a diamond, contributes its items once).
//! Every diagnostic of every stage is collected; a failure carries them all.

use crate::check::{self, CheckedSpec, Shaping};
use crate::diag::{self, Code, Diagnostic};
pub use crate::ir::WeightScale;
use crate::ir::{self, Program};
use crate::source::{SourceFile, SourceId, Sources};
use crate::syntax::{self, ast};
use pbrsc_schema::Schema;
use std::collections::HashMap;
use std::io;
use std::path::{Component, Path, PathBuf};

/// Largest spec file pbrsc reads.
pub const MAX_FILE_BYTES: u64 = 4 << 20;
/// Deepest chain of includes.
pub const MAX_INCLUDE_DEPTH: usize = 32;

#[derive(Clone, Debug, Default, PartialEq)]
pub struct CompileOptions {
    /// The command line's choice of form for `shape` terms, over the spec's own.
    pub shaping: Option<Shaping>,
    /// Factors on the weights of named terms of the variant (`--weight NAME=SCALE`).
    pub weight_scales: Vec<WeightScale>,
}

/// A compiled spec.
#[derive(Debug)]
pub struct Compiled {
    pub program: Program,
    /// The options it was compiled with (a run folder records them).
    pub options: CompileOptions,
    /// The checked spec the program was lowered from (other variants lower from it too).
    pub checked: CheckedSpec,
    pub warnings: Vec<Diagnostic>,
    pub sources: Sources,
    /// Includes that named a file already read by another path.
    pub aliases: Vec<Alias>,
}

/// An include that named a file already read through another path (a
/// symbolic link, say): the file is read once, and a copy of the spec
/// elsewhere must read `path` as `file` again.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Alias {
    /// The path the include resolved to.
    pub path: PathBuf,
    /// The path the file was read from.
    pub file: PathBuf,
}

impl Compiled {
    pub fn render_warnings(&self, color: bool) -> String {
        diag::render_all(&self.warnings, &self.sources, color)
    }
}

/// A spec that did not compile: every diagnostic (errors and warnings) found.
#[derive(Debug, thiserror::Error)]
#[error("{}", self.render_plain())]
pub struct CompileFailure {
    pub diagnostics: Vec<Diagnostic>,
    pub sources: Sources,
}

impl CompileFailure {
    pub fn errors(&self) -> impl Iterator<Item = &Diagnostic> {
        self.diagnostics.iter().filter(|d| d.is_error())
    }

    /// Every diagnostic, with ANSI colours when `color` (for a terminal).
    pub fn render(&self, color: bool) -> String {
        diag::render_all(&self.diagnostics, &self.sources, color)
    }

    /// Colourless, for tests and logs.
    pub fn render_plain(&self) -> String {
        self.render(false)
    }
}

/// Where spec files come from: the file system, or memory (for tests).
pub trait SourceLoader {
    fn load(&self, path: &Path) -> io::Result<String>;
    /// A key that is equal for two paths to the same file.
    fn identity(&self, path: &Path) -> PathBuf {
        normalize(path)
    }
    /// The schema of the robot file at `path`, which an `env` line names
    /// (resolved against that line's file), or why it cannot be used. The
    /// language knows no robot files: a loader that can read them says so.
    fn robot(&self, path: &Path) -> Result<Schema, String> {
        Err(format!(
            "{}: robot files are read by the pbrsc command, not by this compilation",
            path.display()
        ))
    }
}

/// Reads spec files from disk.
pub struct FsLoader;

impl SourceLoader for FsLoader {
    fn load(&self, path: &Path) -> io::Result<String> {
        let meta = std::fs::metadata(path)?;
        if !meta.is_file() {
            // A directory, or a device that may never end (`/dev/zero`).
            return Err(io::Error::other("it is not a regular file"));
        }
        if meta.len() > MAX_FILE_BYTES {
            return Err(io::Error::other(format!(
                "it is larger than {MAX_FILE_BYTES} bytes"
            )));
        }
        let bytes = std::fs::read(path)?;
        String::from_utf8(bytes).map_err(|e| {
            let (line, column) = line_column(e.as_bytes(), e.utf8_error().valid_up_to());
            io::Error::other(format!(
                "it is not valid UTF-8: the first bad byte is at line {line}, column {column}"
            ))
        })
    }

    fn identity(&self, path: &Path) -> PathBuf {
        std::fs::canonicalize(path).unwrap_or_else(|_| normalize(path))
    }
}

/// The 1-based line and column (in characters) of byte `at`, whose prefix is valid UTF-8.
fn line_column(bytes: &[u8], at: usize) -> (usize, usize) {
    let before = std::str::from_utf8(&bytes[..at]).unwrap_or_default();
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// Spec files held in memory, by path.
#[derive(Default)]
pub struct MemoryLoader {
    pub files: HashMap<PathBuf, String>,
    /// Paths that are other names of a file of `files` (see [`Alias`]).
    pub aliases: HashMap<PathBuf, PathBuf>,
}

impl MemoryLoader {
    pub fn with(mut self, path: impl Into<PathBuf>, text: impl Into<String>) -> Self {
        self.files.insert(normalize(&path.into()), text.into());
        self
    }

    /// `alias` is another name of the file `file`.
    pub fn with_alias(mut self, alias: impl Into<PathBuf>, file: impl Into<PathBuf>) -> Self {
        self.aliases
            .insert(normalize(&alias.into()), normalize(&file.into()));
        self
    }
}

impl SourceLoader for MemoryLoader {
    fn load(&self, path: &Path) -> io::Result<String> {
        self.files
            .get(&self.identity(path))
            .cloned()
            .ok_or_else(|| io::Error::new(io::ErrorKind::NotFound, "no such file"))
    }

    fn identity(&self, path: &Path) -> PathBuf {
        let path = normalize(path);
        self.aliases.get(&path).cloned().unwrap_or(path)
    }
}

/// `a/./b/../c` -> `a/c`, without touching the file system.
pub fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for part in path.components() {
        match part {
            Component::CurDir => {}
            Component::ParentDir if out.file_name().is_some_and(|n| n != "..") => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// Compiles the spec at `path` (its includes read from disk).
pub fn compile_file(path: &Path, options: &CompileOptions) -> Result<Compiled, CompileFailure> {
    compile_with(&FsLoader, path, options)
}

/// Compiles a spec given as text; `name` is its path for diagnostics and
/// the directory its includes are read from (on disk).
pub fn compile_source(
    name: &str,
    text: &str,
    options: &CompileOptions,
) -> Result<Compiled, CompileFailure> {
    let mut loaded = Loaded::new(&FsLoader);
    loaded.add_root(Path::new(name), text.to_string());
    finish(loaded, options)
}

/// Compiles the spec at `path` through `loader`.
pub fn compile_with(
    loader: &dyn SourceLoader,
    path: &Path,
    options: &CompileOptions,
) -> Result<Compiled, CompileFailure> {
    let mut loaded = Loaded::new(loader);
    match loader.load(path) {
        Ok(text) => loaded.add_root(path, text),
        Err(e) => {
            let d = Diagnostic::new(
                Code::UnreadableFile,
                format!("cannot read `{}`: {e}", path.display()),
            )
            .help("check the path; specs are UTF-8 text files");
            return Err(CompileFailure {
                diagnostics: vec![d],
                sources: loaded.sources,
            });
        }
    }
    finish(loaded, options)
}

fn finish(loaded: Loaded, options: &CompileOptions) -> Result<Compiled, CompileFailure> {
    let Loaded {
        sources,
        files,
        order,
        mut diagnostics,
        incomplete,
        loader,
        aliases,
        ..
    } = loaded;
    if incomplete {
        sort_by_position(&mut diagnostics);
        return Err(CompileFailure {
            diagnostics,
            sources,
        });
    }
    let locate = |env: &ast::EnvName| {
        let dir = sources.get(env.span.source).dir();
        normalize(&dir.join(&env.name))
    };
    let robots = |path: &Path| loader.robot(path);
    let input = check::Input {
        items: order.iter().map(|&(f, i)| &files[f].items[i]).collect(),
        broken: files.iter().flat_map(|f| f.broken.iter()).collect(),
        root: SourceId(0),
        locate: &locate,
        robots: &robots,
    };
    let (checked, check_diagnostics) = check::check(&input);
    diagnostics.extend(check_diagnostics);
    sort_by_position(&mut diagnostics);
    let options = match &checked {
        Some(checked) => resolve_scale_names(checked, options),
        None => options.clone(),
    };
    if let Some(checked) = &checked {
        diagnostics.extend(check_weight_scales(checked, &options));
    }
    match checked {
        Some(checked) if !diag::has_errors(&diagnostics) => {
            let program = ir::lower_scaled(&checked, options.shaping, &options.weight_scales);
            Ok(Compiled {
                program,
                options,
                checked,
                warnings: diagnostics,
                sources,
                aliases,
            })
        }
        _ => Err(CompileFailure {
            diagnostics,
            sources,
        }),
    }
}

/// The options with each `--weight` naming its term as the spec spells it:
/// term names are canonical like every name (`--weight sigma=2` scales `σ`).
fn resolve_scale_names(checked: &CheckedSpec, options: &CompileOptions) -> CompileOptions {
    let mut options = options.clone();
    for ws in &mut options.weight_scales {
        let key = check::canonical(&ws.term);
        if let Some(t) = checked
            .terms
            .iter()
            .find(|t| check::canonical(&t.name) == key)
        {
            ws.term = t.name.clone();
        }
    }
    options
}

/// Every `--weight NAME=SCALE` must name a term of the variant being
/// compiled, once, with a positive finite factor, and the scaled weight
/// must be a finite f32 (the type the evaluator multiplies by).
fn check_weight_scales(checked: &CheckedSpec, options: &CompileOptions) -> Vec<Diagnostic> {
    let variant = checked.variant(options.shaping);
    let mut diagnostics = Vec::new();
    for (i, ws) in options.weight_scales.iter().enumerate() {
        let flag = format!("--weight {}={}", ws.term, ws.scale);
        if !(ws.scale.is_finite() && ws.scale > 0.0) {
            diagnostics.push(
                Diagnostic::new(
                    Code::BadWeight,
                    format!("`{flag}`: a weight scale must be a positive finite number"),
                )
                .help("scales multiply the spec's weight: 0.5 halves it, 2 doubles it"),
            );
        } else if options.weight_scales[..i].iter().any(|w| w.term == ws.term) {
            diagnostics.push(
                Diagnostic::new(
                    Code::BadWeight,
                    format!("`--weight {}` is given twice", ws.term),
                )
                .help("give each term one scale"),
            );
        } else if !checked.terms.iter().any(|t| t.name == ws.term) {
            let names = checked.terms.iter().map(|t| t.name.as_str());
            let help = check::did_you_mean(&ws.term, names).unwrap_or_else(|| {
                let all: Vec<&str> = checked.terms.iter().map(|t| t.name.as_str()).collect();
                format!("the spec's terms: {}", all.join(", "))
            });
            diagnostics.push(
                Diagnostic::new(
                    Code::UnknownTerm,
                    format!("`{flag}`: the spec has no term `{}`", ws.term),
                )
                .help(help),
            );
        } else if let Some(t) = variant.terms.iter().find(|t| t.name == ws.term) {
            diagnostics.extend(scaled_weight_problem(t.weight * ws.scale, &flag));
        } else {
            diagnostics.push(
                Diagnostic::new(
                    Code::UnknownTerm,
                    format!(
                        "`{flag}`: `{}` is not part of the `{}` variant",
                        ws.term,
                        variant.shaping.keyword()
                    ),
                )
                .help(
                    "`shape` terms are left out of the baseline (`--shaping off`), and a term \
                     whose weight in this form is 0 is left out of it",
                ),
            );
        }
    }
    diagnostics
}

/// Why the weight `scaled` that `flag` (`--weight NAME=SCALE`) makes is no
/// weight the evaluator can use: it multiplies by it as an f32.
fn scaled_weight_problem(scaled: f64, flag: &str) -> Option<Diagnostic> {
    let e = pbrsc_config::f32_in(flag, scaled, pbrsc_config::Interval::FINITE).err()?;
    Some(
        Diagnostic::new(
            Code::BadWeight,
            format!("`{flag}`: the scaled weight is {}", e.problem),
        )
        .help("the evaluator multiplies by the weight as an f32"),
    )
}

fn sort_by_position(diagnostics: &mut [Diagnostic]) {
    diagnostics.sort_by_key(|d| d.span().map(|s| (s.source, s.start)));
}

/// Files read so far, and the order of their items with includes inlined.
struct Loaded<'l> {
    loader: &'l dyn SourceLoader,
    sources: Sources,
    /// Parsed files, indexed like `sources`.
    files: Vec<ast::File>,
    /// `(file, item)` of every non-include item, in include order.
    order: Vec<(usize, usize)>,
    diagnostics: Vec<Diagnostic>,
    /// Identity of each file read, to read it once.
    seen: HashMap<PathBuf, SourceId>,
    /// An include could not be read: the spec's items are incomplete, and
    /// checking them would only report what the missing file defines.
    incomplete: bool,
    /// Includes of a file read already, by another path.
    aliases: Vec<Alias>,
}

impl<'l> Loaded<'l> {
    fn new(loader: &'l dyn SourceLoader) -> Self {
        Loaded {
            loader,
            sources: Sources::new(),
            files: Vec::new(),
            order: Vec::new(),
            diagnostics: Vec::new(),
            seen: HashMap::new(),
            incomplete: false,
            aliases: Vec::new(),
        }
    }

    fn add_root(&mut self, path: &Path, text: String) {
        let name = path.display().to_string();
        let id = self.add_file(name, path.to_path_buf(), text);
        let mut stack = vec![id];
        self.visit(id, &mut stack);
    }

    fn add_file(&mut self, name: String, path: PathBuf, text: String) -> SourceId {
        let identity = self.loader.identity(&path);
        let id = self.sources.add(SourceFile::new(name, path, text));
        self.seen.insert(identity, id);
        let (file, diagnostics) = syntax::parse(id, &self.sources.get(id).text);
        self.diagnostics.extend(diagnostics);
        self.files.push(file);
        id
    }

    /// Appends the items of `id` to the order, visiting includes where they appear.
    fn visit(&mut self, id: SourceId, stack: &mut Vec<SourceId>) {
        let file_index = id.0 as usize;
        for item_index in 0..self.files[file_index].items.len() {
            match &self.files[file_index].items[item_index] {
                ast::Item::Include(include) => {
                    let include = include.clone();
                    self.include(id, &include, stack);
                }
                _ => self.order.push((file_index, item_index)),
            }
        }
    }

    fn include(&mut self, from: SourceId, include: &ast::Include, stack: &mut Vec<SourceId>) {
        let from_file = self.sources.get(from);
        // `include "."` names the including file's folder: `.`, never an empty path.
        let dot = |p: PathBuf| {
            if p.as_os_str().is_empty() {
                PathBuf::from(".")
            } else {
                p
            }
        };
        let path = dot(normalize(&from_file.dir().join(&include.path)));
        let name = dot(normalize(
            &Path::new(&from_file.name)
                .parent()
                .unwrap_or(Path::new(""))
                .join(&include.path),
        ))
        .display()
        .to_string();
        if let Some(&seen) = self.seen.get(&self.loader.identity(&path)) {
            if stack.contains(&seen) {
                self.diagnostics.push(self.cycle(include, seen, stack));
            }
            let file = self.sources.get(seen).path.clone();
            if normalize(&file) != path && !self.aliases.iter().any(|a| a.path == path) {
                self.aliases.push(Alias { path, file });
            }
            return; // read once: its items are already in the order
        }
        if stack.len() >= MAX_INCLUDE_DEPTH {
            self.incomplete = true;
            self.diagnostics.push(
                Diagnostic::new(Code::TooDeep, "includes are nested too deeply").label(
                    include.span,
                    format!("more than {MAX_INCLUDE_DEPTH} files deep"),
                ),
            );
            return;
        }
        match self.loader.load(&path) {
            Ok(text) => {
                let id = self.add_file(name, path, text);
                stack.push(id);
                self.visit(id, stack);
                stack.pop();
            }
            Err(e) => {
                self.incomplete = true;
                self.diagnostics.push(
                    Diagnostic::new(
                        Code::UnreadableFile,
                        format!("cannot include `{}`: {e}", include.path),
                    )
                    .label(include.span, format!("looked for `{name}`"))
                    .help("include paths are relative to the file that includes them"),
                );
            }
        }
    }

    fn cycle(&self, include: &ast::Include, target: SourceId, stack: &[SourceId]) -> Diagnostic {
        let start = stack.iter().position(|&s| s == target).unwrap_or(0);
        let chain: Vec<&str> = stack[start..]
            .iter()
            .chain(std::iter::once(&target))
            .map(|&s| self.sources.get(s).name.as_str())
            .collect();
        Diagnostic::new(
            Code::IncludeCycle,
            format!("`{}` includes itself", self.sources.get(target).name),
        )
        .label(include.span, "this include closes the cycle")
        .note(format!("the cycle: {}", chain.join(" -> ")))
        .help("move what both files need into a third file that both include")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diag::Code;

    fn compile(loader: &MemoryLoader, root: &str) -> Result<Compiled, CompileFailure> {
        compile_with(loader, Path::new(root), &CompileOptions::default())
    }

    #[test]
    fn includes_resolve_relative_to_the_including_file() {
        let loader = MemoryLoader::default()
            .with(
                "specs/main.reward",
                "include \"parts/terms.reward\"\nreward top 1 z",
            )
            .with(
                "specs/parts/terms.reward",
                "include \"../common.reward\"\nreward part 1 z * k",
            )
            .with("specs/common.reward", "env humanoid\nlet k = 2");
        let compiled = compile(&loader, "specs/main.reward").unwrap_or_else(|f| panic!("{f}"));
        let names: Vec<&str> = compiled
            .program
            .terms()
            .iter()
            .map(|t| t.name.as_str())
            .collect();
        assert_eq!(names, ["part", "top"]);
        let files: Vec<&str> = compiled
            .sources
            .iter()
            .map(|(_, f)| f.name.as_str())
            .collect();
        assert_eq!(
            files,
            [
                "specs/main.reward",
                "specs/parts/terms.reward",
                "specs/common.reward"
            ]
        );
    }

    #[test]
    fn a_file_included_twice_contributes_once() {
        let loader = MemoryLoader::default()
            .with(
                "a.reward",
                "include \"b.reward\"\ninclude \"c.reward\"\nreward a 1 k",
            )
            .with("b.reward", "include \"d.reward\"\nreward b 1 k")
            .with("c.reward", "include \"./d.reward\"\nreward c 1 k")
            .with("d.reward", "env humanoid\nlet k = z");
        let compiled = compile(&loader, "a.reward").unwrap_or_else(|f| panic!("{f}"));
        assert_eq!(compiled.program.terms().len(), 3);
    }

    #[test]
    fn errors_in_included_files_name_those_files() {
        let loader = MemoryLoader::default()
            .with(
                "a.reward",
                "env humanoid\ninclude \"b.reward\"\nreward a 1 z",
            )
            .with("b.reward", "reward b 1 hieght");
        let failure = compile(&loader, "a.reward").unwrap_err();
        assert_eq!(failure.diagnostics.len(), 1);
        assert!(
            failure.render_plain().contains("b.reward:1:12"),
            "{}",
            failure.render_plain()
        );
    }

    #[test]
    fn cycles_and_missing_files_are_reported() {
        let loader = MemoryLoader::default()
            .with(
                "a.reward",
                "env humanoid\ninclude \"b.reward\"\nreward a 1 z",
            )
            .with("b.reward", "include \"a.reward\"");
        let failure = compile(&loader, "a.reward").unwrap_err();
        assert_eq!(
            failure.errors().map(|d| d.code).collect::<Vec<_>>(),
            [Code::IncludeCycle]
        );
        let failure = compile(&loader, "nowhere.reward").unwrap_err();
        assert_eq!(failure.diagnostics[0].code, Code::UnreadableFile);
    }

    #[test]
    fn invalid_utf8_names_the_line_and_column_of_the_first_bad_byte() {
        let dir = std::env::temp_dir().join(format!("pbrsc-utf8-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bad.reward");
        std::fs::write(&path, b"env humanoid\nreward a 1 \xcf\x83 + \xff z\n").unwrap();
        let failure = compile_file(&path, &CompileOptions::default()).unwrap_err();
        let text = failure.render_plain();
        assert!(text.contains("line 2, column 16"), "{text}");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn paths_normalize_without_the_file_system() {
        assert_eq!(
            normalize(Path::new("a/./b/../c.reward")),
            PathBuf::from("a/c.reward")
        );
        assert_eq!(normalize(Path::new("../x/../y")), PathBuf::from("../y"));
    }
}
