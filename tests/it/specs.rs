//! The study's specs and the examples: they compile, and their IR under every variant is pinned.

use crate::support::files::reward_files;
use pbrsc_lang::driver::compile_with;
use pbrsc_lang::{CompileOptions, Shaping, compile_file};
use pbrsc_run::robots::RobotLoader;
use std::path::Path;

fn stem(path: &Path) -> String {
    path.file_stem().unwrap().to_string_lossy().into_owned()
}

#[test]
fn every_spec_compiles_without_warnings_and_its_ir_is_pinned_for_every_variant() {
    let variants = [
        ("spec", None),
        ("direct", Some(Shaping::Direct)),
        ("potential", Some(Shaping::Potential)),
        ("off", Some(Shaping::Off)),
    ];
    let files = reward_files("specs");
    assert_eq!(files.len(), 4, "{files:?}");
    for path in &files {
        for (variant, shaping) in variants {
            let compiled = compile_file(
                path,
                &CompileOptions {
                    shaping,
                    ..CompileOptions::default()
                },
            )
            .unwrap_or_else(|f| panic!("{f}"));
            assert!(
                compiled.warnings.is_empty(),
                "{}",
                compiled.render_warnings(false)
            );
            let name = format!("{}__{variant}", stem(path));
            insta::assert_snapshot!(name, compiled.program.dump());
        }
    }
}

#[test]
fn examples_compile_without_warnings() {
    let files = reward_files("examples");
    assert!(files.len() >= 2);
    for path in &files {
        // Through the loader that reads robot files (examples/go2_walk.reward's).
        let compiled = compile_with(&RobotLoader, path, &CompileOptions::default())
            .unwrap_or_else(|f| panic!("{f}"));
        assert!(
            compiled.warnings.is_empty(),
            "{}",
            compiled.render_warnings(false)
        );
        insta::assert_snapshot!(format!("example__{}", stem(path)), compiled.program.dump());
    }
}

#[test]
fn the_three_study_specs_choose_their_variant_themselves() {
    let shaping = |file: &str| {
        let compiled = compile_file(Path::new(file), &CompileOptions::default()).unwrap();
        compiled.program.shaping()
    };
    assert_eq!(shaping("specs/pbrs.reward"), Shaping::Potential);
    assert_eq!(shaping("specs/drs.reward"), Shaping::Direct);
    // The combined spec falls back to the default form: potentials.
    assert_eq!(shaping("specs/shaped.reward"), Shaping::DEFAULT);
}

#[test]
fn variants_share_the_baseline_terms_and_mark_only_shaping_as_non_baseline() {
    let terms = |shaping| {
        let compiled = compile_file(
            Path::new("specs/shaped.reward"),
            &CompileOptions {
                shaping: Some(shaping),
                ..CompileOptions::default()
            },
        )
        .unwrap();
        compiled.program.terms().to_vec()
    };
    let baseline_names = [
        "lin_vel",
        "ang_vel",
        "action_rate",
        "action_rate2",
        "torques",
        "torque_limits",
        "joint_limits",
        "termination",
    ];
    let off = terms(Shaping::Off);
    assert_eq!(
        off.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(),
        baseline_names
    );
    assert!(off.iter().all(|t| t.baseline));
    for shaping in [Shaping::Direct, Shaping::Potential] {
        let all = terms(shaping);
        assert_eq!(all.len(), 11);
        assert!(all[..8].iter().all(|t| t.baseline));
        assert!(all[8..].iter().all(|t| !t.baseline));
        let names: Vec<&str> = all[8..].iter().map(|t| t.name.as_str()).collect();
        assert_eq!(names, ["orientation", "height", "joint_reg"]);
    }
    // Same baseline, same fingerprint of the baseline program, whichever file it comes from.
    let baseline = compile_file(
        Path::new("specs/baseline.reward"),
        &CompileOptions::default(),
    )
    .unwrap();
    let shaped_off = compile_file(
        Path::new("specs/shaped.reward"),
        &CompileOptions {
            shaping: Some(Shaping::Off),
            ..CompileOptions::default()
        },
    )
    .unwrap();
    assert_eq!(baseline.program.terms(), shaped_off.program.terms());
}
