//! The language fuzzed (issue 41): a grammar-aware random spec generator
//! (items, expressions, functions that call functions, units, settings,
//! curricula on constants and terms (then evaluated again at a later progress),
//! numbers at f32's and f64's edges, CR and LF endings) and seeded mutations
//! of every spec in the repository (`specs/`, `examples/`, the bad-spec
//! corpus), each compiled (and, if it compiles, evaluated one step) with no
//! panic, none slower than 1 s and none allocating more than 256 MiB.
//!
//! `cargo test` runs it for about 3 s. By hand, for longer:
//! `PBRSC_FUZZ_SECONDS=600 PBRSC_FUZZ_SEED=7 cargo test --release --locked
//! --test it -- fuzz --nocapture` (it prints how many specs it ran).

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use pbrsc_eval::Evaluator;
use pbrsc_lang::driver::{CompileOptions, MemoryLoader, compile_with};
use pbrsc_schema::humanoid;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::no_alloc::{peak_bytes, reset_peak};

const SIGNALS: &[&str] = &[
    "z",
    "v",
    "omega",
    "ω",
    "q",
    "qd",
    "a",
    "tau",
    "τ",
    "cmd",
    "dt",
    "done",
    "failed",
    "heading",
    "gravity",
    "contact",
    "foot_vel",
    "foot_pos",
    "q_default",
];
const UNARY: &[&str] = &[
    "exp", "abs", "sqrt", "sum", "mean", "norm", "sin", "tanh", "wrap", "erf", "sqexp", "min",
    "max", "any", "all",
];
const NUMBERS: &[&str] = &[
    "0", "1", "2.5", "-1e-3", "1e300", "1e39", "3.4e38", "1e-320", "1e-45", "1e999", "0.99",
    "1000000", "50",
];
const UNITS: &[&str] = &["m", "s", "rad", "m/s", "rad/s", "kg", "N m", "m^50", "s^-2"];

/// A random spec, built item by item from the grammar.
struct Generator {
    rng: ChaCha8Rng,
    functions: usize,
    lets: usize,
}

impl Generator {
    fn pick<'a>(&mut self, from: &[&'a str]) -> &'a str {
        from[self.rng.random_range(0..from.len())]
    }

    fn expr(&mut self, depth: u32) -> String {
        let leaf = depth == 0 || self.rng.random_bool(0.3);
        if leaf {
            return match self.rng.random_range(0..5) {
                0 => self.pick(NUMBERS).to_string(),
                1 => format!("{} {}", self.pick(NUMBERS), self.pick(UNITS)),
                2 if self.lets > 0 => format!("l{}", self.rng.random_range(0..self.lets)),
                3 => format!("{}[{}]", self.pick(SIGNALS), self.rng.random_range(0..12)),
                _ => self.pick(SIGNALS).to_string(),
            };
        }
        let d = depth - 1;
        match self.rng.random_range(0..9) {
            0 => format!("({} + {})", self.expr(d), self.expr(d)),
            1 => format!("{} * {}", self.expr(d), self.expr(d)),
            2 => format!("{} / {}", self.expr(d), self.expr(d)),
            3 => format!("{}^{}", self.expr(d), self.pick(NUMBERS)),
            4 => format!("{}({})", self.pick(UNARY), self.expr(d)),
            5 => format!(
                "if {} > {} then {} else {}",
                self.expr(d),
                self.expr(d),
                self.expr(d),
                self.expr(d)
            ),
            6 => format!(
                "prev({}, {})",
                self.pick(SIGNALS),
                self.rng.random_range(0..4)
            ),
            7 if self.functions > 0 => {
                let f = self.rng.random_range(0..self.functions);
                format!("f{f}({})", self.expr(d))
            }
            _ => format!("[{}, {}]", self.expr(d), self.expr(d)),
        }
    }

    fn item(&mut self, text: &mut String) {
        match self.rng.random_range(0..10) {
            0 => {
                // A function calling the previous one several times: inlining grows fast.
                let n = self.functions;
                let body = if n == 0 {
                    "x + 1".to_string()
                } else {
                    let calls = self.rng.random_range(1..5);
                    let parts: Vec<String> =
                        (0..calls).map(|k| format!("f{}(x + {k})", n - 1)).collect();
                    parts.join(" + ")
                };
                *text += &format!("fn f{n}(x) = {body}");
                self.functions += 1;
            }
            1 | 2 => {
                let e = self.expr(3);
                *text += &format!("let l{} = {e}", self.lets);
                self.lets += 1;
            }
            3 => {
                let (n, e) = (self.lets, self.expr(2));
                *text += &format!("state s{n} = prev(s{n}) * {e} + 1");
            }
            4 => *text += &format!("gamma_s = {}", self.pick(NUMBERS)),
            5 => *text += "# a comment",
            6 => {
                // A constant and a curriculum on it, or on a term, or on nothing.
                let n = self.lets;
                let (number, unit) = (self.pick(NUMBERS), self.pick(UNITS));
                *text += &format!("let l{n} = {number} {unit} ");
                self.lets += 1;
                let name = match self.rng.random_range(0..3) {
                    0 => format!("l{}", self.rng.random_range(0..self.lets)),
                    1 => self.pick(&["a", "b", "σ"]).to_string(),
                    _ => "nothing".to_string(),
                };
                let (x, y) = (self.pick(NUMBERS), self.pick(NUMBERS));
                let schedule = match self.rng.random_range(0..3) {
                    0 => format!("ramp(iteration, {x}, {y}, 0.5, {x})"),
                    1 => format!("step(env_step, {x}, {y}, 1)"),
                    _ => format!("ramp(iteration, 0, {y}, {x}, {y})"),
                };
                let end = self.pick(&["\n", "\r\n"]);
                *text += &format!("{end}curriculum {name} = {schedule}");
            }
            _ => {
                let kind = self.pick(&["reward", "potential", "shape"]);
                let name = self.pick(&["a", "b", "σ", "sigma", "step", "total", "q\u{307}_pen"]);
                let w = self.pick(NUMBERS);
                let e = self.expr(4);
                *text += &format!("{kind} {name} {w} {e}");
            }
        }
    }

    fn spec(&mut self) -> String {
        self.functions = 0;
        self.lets = 0;
        let end = self.pick(&["\n", "\r\n", "\r"]);
        let mut text = format!("env humanoid{end}");
        for _ in 0..self.rng.random_range(1..12) {
            self.item(&mut text);
            text += end;
        }
        text
    }
}

/// One seeded change to `text`: bytes flipped, a span cut or repeated, a
/// line moved, a token put in.
fn mutate(rng: &mut ChaCha8Rng, text: &str) -> String {
    let mut bytes = text.as_bytes().to_vec();
    for _ in 0..rng.random_range(1..4) {
        if bytes.is_empty() {
            break;
        }
        let at = rng.random_range(0..bytes.len());
        let len = rng.random_range(0..(bytes.len() - at).min(40) + 1);
        match rng.random_range(0..6) {
            0 => bytes[at] = rng.random(),
            1 => {
                bytes.drain(at..at + len);
            }
            2 => {
                let copy = bytes[at..at + len].to_vec();
                bytes.splice(at..at, copy.iter().cycle().take(len * 4).copied());
            }
            3 => bytes.truncate(at),
            4 => {
                let token = [
                    "(", ")", "^50", "1e39", "\r", "\u{feff}", "\0", "prev(", "f0(", ",",
                ];
                let token = token[rng.random_range(0..token.len())];
                bytes.splice(at..at, token.bytes());
            }
            _ => {
                let text = String::from_utf8_lossy(&bytes).into_owned();
                let mut lines: Vec<&str> = text.lines().collect();
                if lines.len() > 1 {
                    let (i, j) = (
                        rng.random_range(0..lines.len()),
                        rng.random_range(0..lines.len()),
                    );
                    lines.swap(i, j);
                }
                bytes = lines.join("\n").into_bytes();
            }
        }
    }
    String::from_utf8_lossy(&bytes).into_owned()
}

fn reward_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap().flatten() {
        let path = entry.path();
        if path.is_dir() {
            reward_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "reward") {
            out.push(path);
        }
    }
}

/// Compiles `text` as `specs/fuzz.reward` (its includes from the repository's
/// specs, in memory) and, if it compiles, evaluates one step.
fn run_one(loader: &MemoryLoader, text: &str) -> (Duration, usize) {
    let loader = MemoryLoader {
        files: loader.files.clone(),
        aliases: Default::default(),
    }
    .with("specs/fuzz.reward", text);
    reset_peak();
    let start = Instant::now();
    let compiled = compile_with(
        &loader,
        Path::new("specs/fuzz.reward"),
        &CompileOptions::default(),
    );
    if let Ok(compiled) = compiled {
        let schema = humanoid();
        if let Ok(mut evaluator) = Evaluator::new(&compiled.program, &schema, 2) {
            let batch = pbrsc_schema::SignalBatch::new(&schema, 2);
            evaluator.reset_all(&batch);
            let _ = evaluator.eval(&batch);
            // A curriculum's constants move: the code is compiled again.
            evaluator.set_progress(pbrsc_lang::check::Progress {
                iterations: 7,
                env_steps: 1000,
            });
            let _ = evaluator.eval(&batch);
        }
    }
    (start.elapsed(), peak_bytes())
}

#[test]
fn the_language_survives_random_and_mutated_specs() {
    let seconds: u64 = std::env::var("PBRSC_FUZZ_SECONDS").map_or(3, |s| s.parse().unwrap());
    let seed: u64 = std::env::var("PBRSC_FUZZ_SEED").map_or(41, |s| s.parse().unwrap());
    let mut corpus = Vec::new();
    for dir in ["specs", "examples", "tests/data/bad"] {
        reward_files(Path::new(dir), &mut corpus);
    }
    corpus.sort();
    let mut loader = MemoryLoader::default();
    let mut texts = Vec::new();
    for path in &corpus {
        let text = String::from_utf8_lossy(&std::fs::read(path).unwrap()).into_owned();
        loader = loader.with(path.clone(), text.clone());
        texts.push(text);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut generator = Generator {
        rng: ChaCha8Rng::seed_from_u64(seed + 1),
        functions: 0,
        lets: 0,
    };
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let (mut generated, mut mutated) = (0usize, 0usize);
    while Instant::now() < deadline || mutated < texts.len() {
        // Every corpus spec is mutated at least once, then at random.
        let text = if generated <= mutated {
            generated += 1;
            generator.spec()
        } else {
            let base = if mutated < texts.len() {
                &texts[mutated]
            } else {
                &texts[rng.random_range(0..texts.len())]
            };
            mutated += 1;
            mutate(&mut rng, base)
        };
        let (took, peak) = run_one(&loader, &text);
        assert!(took < Duration::from_secs(1), "{took:?} on:\n{text}");
        assert!(peak < 256 << 20, "{peak} bytes on:\n{text}");
    }
    eprintln!(
        "fuzz: {} specs ({generated} generated, {mutated} mutations of {} repository specs), seed {seed}",
        generated + mutated,
        texts.len()
    );
    assert!(
        generated + mutated > 100,
        "only {} specs in {seconds} s",
        generated + mutated
    );
}
