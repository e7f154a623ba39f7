//! Robots given as a URDF plus a robot file, through the binary: a toy
//! two-legged walker the tests write (one foot an STL mesh, found by a
//! relative path) named by a spec's `env "robot.toml"` line; its signals,
//! check, train, resume, play, plot, export, Python emission, bench and sweep;
//! the run folder's own copy of the robot; bad robot files as clear errors.

use crate::support::binary::{Scratch, pbrsc, pbrsc_ok, read_json, str_of, text};
use std::path::Path;

const TOY_URDF: &str = r#"<robot name="toy_walker">
  <link name="base">
    <inertial><mass value="4"/><inertia ixx="0.03" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.05"/></inertial>
    <collision><geometry><box size="0.3 0.2 0.1"/></geometry></collision>
  </link>
  <link name="left_thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0005"/></inertial></link>
  <joint name="left_hip" type="revolute"><parent link="base"/><child link="left_thigh"/>
    <origin xyz="0 0.1 -0.05"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="30" velocity="20"/></joint>
  <link name="left_shank"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0003"/></inertial>
    <collision><origin xyz="0 0 -0.2"/><geometry><mesh filename="meshes/foot.stl"/></geometry></collision></link>
  <joint name="left_knee" type="revolute"><parent link="left_thigh"/><child link="left_shank"/>
    <origin xyz="0 0 -0.2"/><axis xyz="0 1 0"/><limit lower="-2" upper="0.1" effort="30" velocity="20"/></joint>
  <link name="right_thigh"><inertial><origin xyz="0 0 -0.1"/><mass value="0.5"/>
    <inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.0005"/></inertial></link>
  <joint name="right_hip" type="revolute"><parent link="base"/><child link="right_thigh"/>
    <origin xyz="0 -0.1 -0.05"/><axis xyz="0 1 0"/><limit lower="-1.5" upper="1.5" effort="30" velocity="20"/></joint>
  <link name="right_shank"><inertial><origin xyz="0 0 -0.1"/><mass value="0.3"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.0003"/></inertial>
    <collision><origin xyz="0 0 -0.2"/><geometry><sphere radius="0.03"/></geometry></collision></link>
  <joint name="right_knee" type="revolute"><parent link="right_thigh"/><child link="right_shank"/>
    <origin xyz="0 0 -0.2"/><axis xyz="0 1 0"/><limit lower="-2" upper="0.1" effort="30" velocity="20"/></joint>
</robot>"#;

const TOY_ROBOT: &str = r#"# A toy two-legged walker.
[robot]
urdf = "toy.urdf"
feet = ["left_shank", "right_shank"]

[robot.joints]
groups = { L = "left_*", R = "right_*" }

[robot.bodies]
groups = { L = "left_*", R = "right_*" }

[control]
kp = 20.0
kd = 0.5
default_pose = { hip = 0.3, knee = -0.6 }

[reset]
height = 0.45
"#;

const TOY_SPEC: &str = r#"env "robot/robot.toml"
reward track 1.0 exp(-sum((v.xy - cmd.xy)^2) / 0.25 m^2/s^2)
reward knees 0.1 -sum(abs(q[knee] - q_default[knee])) / 1 rad
reward left 0.1 -abs(q[L.hip] - q[R.hip]) / 1 rad
shape upright 1.0 -sum(g.xy^2)
"#;

/// Tiny runs: 8 robots, 8 steps per iteration, short episodes, small networks.
pub(crate) const TINY: [&str; 14] = [
    "--envs",
    "8",
    "--set",
    "ppo.num_steps_per_env=8",
    "--set",
    "env.reset.episode_s=0.1",
    "--set",
    "ppo.actor_hidden_dims=[32,32]",
    "--set",
    "ppo.critic_hidden_dims=[32,32]",
    "--set",
    "checkpoint_every=1",
    "--iterations",
    "2",
];

/// A box as a binary STL, 0.08 x 0.05 x 0.04 m about its centre.
fn box_stl() -> Vec<u8> {
    let (hx, hy, hz) = (0.04f32, 0.025f32, 0.02f32);
    let v: Vec<[f32; 3]> = (0..8)
        .map(|i| {
            let s = |bit: usize| if i >> bit & 1 == 1 { 1.0 } else { -1.0 };
            [s(2) * hx, s(1) * hy, s(0) * hz]
        })
        .collect();
    let faces = [
        (0, 1, 3),
        (0, 3, 2),
        (4, 6, 7),
        (4, 7, 5),
        (0, 4, 5),
        (0, 5, 1),
        (2, 3, 7),
        (2, 7, 6),
        (0, 2, 6),
        (0, 6, 4),
        (1, 5, 7),
        (1, 7, 3),
    ];
    let mut out = vec![0u8; 80];
    out.extend_from_slice(&(faces.len() as u32).to_le_bytes());
    for (a, b, c) in faces {
        out.extend_from_slice(&[0u8; 12]);
        for i in [a, b, c] {
            for x in v[i] {
                out.extend_from_slice(&x.to_le_bytes());
            }
        }
        out.extend_from_slice(&[0, 0]);
    }
    out
}

/// The toy robot and its spec written into `dir`; the spec's path.
pub(crate) fn write_toy_in(dir: &Path) -> std::path::PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    write_toy(dir, TOY_ROBOT);
    dir.join("walk.reward")
}

/// Writes the toy robot into `dir/robot/` and its spec as `dir/walk.reward`.
fn write_toy(dir: &Path, robot_file: &str) {
    let robot = dir.join("robot");
    std::fs::create_dir_all(robot.join("meshes")).unwrap();
    std::fs::write(robot.join("toy.urdf"), TOY_URDF).unwrap();
    std::fs::write(robot.join("meshes/foot.stl"), box_stl()).unwrap();
    std::fs::write(robot.join("robot.toml"), robot_file).unwrap();
    std::fs::write(dir.join("walk.reward"), TOY_SPEC).unwrap();
}

#[test]
fn a_robot_file_gives_the_spec_its_joints_bodies_and_labels() {
    let scratch = Scratch::new("robot-signals");
    write_toy(&scratch.0, TOY_ROBOT);
    let table = pbrsc_ok(&["signals", str_of(&scratch.path("robot/robot.toml"))]);
    assert!(
        table.contains("Joints, in order: L.hip, L.knee, R.hip, R.knee."),
        "{table}"
    );
    assert!(
        table.contains("Bodies, in order: base, L.thigh, L.shank, R.thigh, R.shank."),
        "{table}"
    );
    assert!(
        table.contains("| `q` |  | per joint (4) | rad |"),
        "{table}"
    );
    let spec = scratch.path("walk.reward");
    let out = pbrsc_ok(&["check", str_of(&spec)]);
    assert!(out.contains("ok, 4 terms"), "{out}");
    // The same robot file through an include in another folder is one environment.
    std::fs::create_dir_all(scratch.path("more")).unwrap();
    std::fs::write(
        scratch.path("more/extra.reward"),
        "env \"../robot/robot.toml\"\nreward alive 1 1\n",
    )
    .unwrap();
    std::fs::write(
        scratch.path("both.reward"),
        format!("include \"more/extra.reward\"\n{TOY_SPEC}"),
    )
    .unwrap();
    pbrsc_ok(&["check", str_of(&scratch.path("both.reward"))]);
    // A label the robot lacks is the checker's error, as for the humanoid.
    std::fs::write(
        scratch.path("bad.reward"),
        "env \"robot/robot.toml\"\nreward r 1 -sum(abs(q[FL.calf])) / 1 rad\n",
    )
    .unwrap();
    let out = pbrsc(&["check", str_of(&scratch.path("bad.reward"))]);
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn a_robot_files_run_keeps_its_own_copy_and_goes_on_without_the_original() {
    let scratch = Scratch::new("robot-run");
    write_toy(&scratch.0, TOY_ROBOT);
    let run = scratch.path("run");
    let mut args = vec!["train", "walk.reward", "--no-progress", "--out", "run"];
    args.extend_from_slice(&TINY);
    let out = crate::support::binary::command(&args)
        .current_dir(&scratch.0)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out.stderr));
    // The copy: the URDF with its mesh renamed into the run, the config pointing at it.
    let urdf = std::fs::read_to_string(run.join("robot/toy.urdf")).unwrap();
    assert!(urdf.contains(r#"filename="meshes/000-foot.stl""#), "{urdf}");
    assert_eq!(
        std::fs::read(run.join("robot/meshes/000-foot.stl")).unwrap(),
        box_stl()
    );
    let config = std::fs::read_to_string(run.join("config.toml")).unwrap();
    assert!(config.contains("urdf = \"robot/toy.urdf\""), "{config}");
    assert!(config.contains("name = \"robot\""), "{config}");
    // The original robot gone, the run resumes, plays, exports and plots from its copy.
    std::fs::remove_dir_all(scratch.path("robot")).unwrap();
    let moved = scratch.path("moved");
    std::fs::rename(&run, &moved).unwrap();
    let moved = str_of(&moved);
    pbrsc_ok(&[
        "train",
        "--resume",
        moved,
        "--iterations",
        "3",
        "--no-progress",
    ]);
    let played = pbrsc_ok(&[
        "play",
        moved,
        "--seconds",
        "0.5",
        "--envs",
        "2",
        "--no-animation",
    ]);
    assert!(played.contains("summary.json"), "{played}");
    let exported = pbrsc_ok(&["export", moved]);
    assert!(
        exported.contains("output `actions` [batch, 4]"),
        "{exported}"
    );
    let bytes = std::fs::read(Path::new(moved).join("policy_iter_000003.onnx")).unwrap();
    let metadata = pbrsc_run::onnx::read_metadata(&bytes).expect("ONNX metadata");
    let meta = |key: &str| {
        metadata
            .iter()
            .find(|(k, _)| k == key)
            .map(|(_, v)| v.clone())
            .unwrap_or_else(|| panic!("no metadata `{key}`"))
    };
    assert_eq!(meta("robot"), "robot");
    let joints: Vec<String> = serde_json::from_str(&meta("joint_order")).unwrap();
    assert_eq!(joints, ["left_hip", "left_knee", "right_hip", "right_knee"]);
    let pose: Vec<f64> = serde_json::from_str(&meta("default_pose")).unwrap();
    assert_eq!(pose, [0.3, -0.6, 0.3, -0.6]);
    pbrsc_ok(&["plot", moved]);
    let summary = read_json(&Path::new(moved).join("play/iter_000003-vx1_vy0_wz0/summary.json"));
    assert!(summary.is_object());
}

#[test]
fn python_emission_bench_and_sweep_take_a_robot_file() {
    let scratch = Scratch::new("robot-study");
    write_toy(&scratch.0, TOY_ROBOT);
    let spec = scratch.path("walk.reward");
    let py = scratch.path("walk.py");
    pbrsc_ok(&[
        "compile",
        str_of(&spec),
        "--emit",
        "python",
        "--out",
        str_of(&py),
    ]);
    let module = std::fs::read_to_string(&py).unwrap();
    assert!(module.contains("env `robot`"), "{}", &module[..400]);
    let bench = scratch.path("bench");
    let mut args = vec![
        "bench",
        str_of(&spec),
        "--seeds",
        "2",
        "--out",
        str_of(&bench),
    ];
    args.extend_from_slice(&TINY);
    pbrsc_ok(&args);
    assert!(bench.join("report/report.md").is_file());
    let sweep = scratch.path("sweep");
    let mut args = vec![
        "sweep",
        str_of(&spec),
        "--term",
        "upright",
        "--form",
        "potential",
        "--scales",
        "0.5",
        "--seeds",
        "2",
        "--out",
        str_of(&sweep),
    ];
    args.extend_from_slice(&TINY);
    pbrsc_ok(&args);
    assert!(sweep.join("report/report.md").is_file());
}

/// `pbrsc check` and `train` on the toy with `robot.toml` replaced: each
/// fails with `needle` in its message, and `train` creates no run folder.
fn refused(robot_file: &str, needle: &str) {
    let scratch = Scratch::new("robot-bad");
    write_toy(&scratch.0, robot_file);
    let spec = scratch.path("walk.reward");
    let out = pbrsc(&["check", str_of(&spec)]);
    let said = text(&out.stdout) + &text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(said.contains("E0036"), "{said}");
    assert!(said.contains(needle), "wanted `{needle}` in:\n{said}");
    assert!(!said.contains("panicked"), "{said}");
    let run = scratch.path("run");
    let out = pbrsc(&["train", str_of(&spec), "--out", str_of(&run)]);
    assert_eq!(out.status.code(), Some(1), "{}", text(&out.stderr));
    assert!(!run.exists(), "a refused robot wrote {}", run.display());
}

#[test]
fn bad_robot_files_are_errors_naming_the_file_line_and_key() {
    refused(
        &TOY_ROBOT.replace("knee = -0.6", "elbow = -0.6"),
        "robot.toml:15: invalid setting `control.default_pose.elbow`",
    );
    refused(
        &TOY_ROBOT.replace("left_shank\", ", "left_toe\", "),
        "left_toe",
    );
    refused(&TOY_ROBOT.replace("kp = 20.0", "kp = -20.0"), "control.kp");
    refused(&TOY_ROBOT.replace("kd = 0.5\n", ""), "control.kd");
    refused(&TOY_ROBOT.replace("toy.urdf", "gone.urdf"), "gone.urdf");
    refused(&TOY_ROBOT.replace("[reset]", "[rest]"), "rest");
    // A URDF that is a device, read without end were it not refused.
    refused(
        &TOY_ROBOT.replace("toy.urdf", "/dev/zero"),
        "not a regular file",
    );
    // A missing mesh, and a robot file that is not there at all.
    let scratch = Scratch::new("robot-bad-mesh");
    write_toy(&scratch.0, TOY_ROBOT);
    std::fs::remove_file(scratch.path("robot/meshes/foot.stl")).unwrap();
    let out = pbrsc(&["check", str_of(&scratch.path("walk.reward"))]);
    let said = text(&out.stdout) + &text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{said}");
    assert!(said.contains("meshes/foot.stl"), "{said}");
    std::fs::remove_dir_all(scratch.path("robot")).unwrap();
    let out = pbrsc(&["signals", str_of(&scratch.path("robot/robot.toml"))]);
    assert_eq!(out.status.code(), Some(1));
    assert!(
        text(&out.stderr).contains("robot.toml"),
        "{}",
        text(&out.stderr)
    );
}
