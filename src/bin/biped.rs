//! `biped`: the model library on the command line. JSON on stdout; on bad input a
//! one-line error on stderr and exit status 2.

use biped_model::pendulum::{checked_generalized_forces, robot_pendulum, PendulumCoords, Pivot, Stance};
use biped_model::{render, urdf};
use biped_model::rnea::{inverse_dynamics, inverse_dynamics_floating, DynamicsWorkspace};
use biped_model::{chain, so3, BaseState, Convention, JointVector, Kinematics, LegPoint, Link, Model, Side};
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::process::ExitCode;

const USAGE: &str = "\
usage: biped <command> [options]

commands:
  fk               --q Q1,...,Q8 [--config FILE] [--convention thesis|chained]
                   joint points, link CoMs and orientations, whole-body CoM (pelvis frame)
  pendulum-forces  --q x,y,alpha,phi,l --qd ... --qdd ... [--mass M] [--g G] [--config FILE]
                   generalized forces F_x, F_y, Q_alpha, Q_phi, F_l (corrected eqs 107-111)
  torques          --q Q1,...,Q8 [--qd ...] [--qdd ...] [--config FILE]
                   [--floating --base-pose x,y,z,qx,qy,qz,qw --base-velocity vx,vy,vz,wx,wy,wz
                    --base-acceleration ax,ay,az,alx,aly,alz]
                   joint torques by recursive Newton-Euler (pelvis fixed, or floating)
  urdf             [--config FILE] [--frame-prefix PREFIX] [--base-frame NAME]
                   URDF of the chained model (same links, joints and tree as the node's TF)
  render           --q Q1,...,Q8 -o FILE.svg [--config FILE] [--convention thesis|chained]
                   [--stance auto|left|right] [--pivot foot_centre|ankle|toe]
                   front and side views: links, joints, CoM (red), pendulum pivot and leg
  config           [--config FILE]   print the (validated) robot description as YAML

Joint values are in the model order θ1..θ8 (the config's `joints` list; default
right_hip_pitch, right_hip_roll, right_knee, right_ankle, left_...). Angles in rad.
Without --config the embedded thesis robot is used.";

struct Args {
    command: String,
    values: HashMap<String, String>,
    flags: Vec<String>,
}

const FLAGS: [&str; 1] = ["floating"];

fn parse_args(raw: Vec<String>) -> Result<Args, String> {
    let mut it = raw.into_iter();
    let command = it.next().ok_or("no command given (try: biped fk --q 0,0,0,0,0,0,0,0)")?;
    let mut values = HashMap::new();
    let mut flags = Vec::new();
    while let Some(arg) = it.next() {
        let arg = if arg == "-o" { "--output".to_string() } else { arg };
        let Some(key) = arg.strip_prefix("--") else {
            return Err(format!("unexpected argument '{arg}'"));
        };
        if let Some((k, v)) = key.split_once('=') {
            values.insert(k.to_string(), v.to_string());
        } else if FLAGS.contains(&key) || key == "help" {
            flags.push(key.to_string());
        } else {
            let v = it.next().ok_or_else(|| format!("--{key} needs a value"))?;
            values.insert(key.to_string(), v);
        }
    }
    Ok(Args { command, values, flags })
}

impl Args {
    fn list(&self, key: &str, len: usize) -> Result<Option<Vec<f64>>, String> {
        let Some(text) = self.values.get(key) else { return Ok(None) };
        let parsed: Result<Vec<f64>, _> = text.split(',').map(|s| s.trim().parse::<f64>()).collect();
        let values = parsed.map_err(|_| format!("--{key}: '{text}' is not a comma-separated list of numbers"))?;
        if values.len() != len {
            return Err(format!("--{key}: expected {len} values, got {}", values.len()));
        }
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(format!("--{key}: value {} is not finite ({})", i + 1, values[i]));
        }
        Ok(Some(values))
    }

    fn required(&self, key: &str, len: usize) -> Result<Vec<f64>, String> {
        self.list(key, len)?.ok_or_else(|| format!("--{key} is required ({len} comma-separated values)"))
    }

    fn number(&self, key: &str) -> Result<Option<f64>, String> {
        match self.values.get(key) {
            None => Ok(None),
            Some(t) => t.parse::<f64>().map(Some).map_err(|_| format!("--{key}: '{t}' is not a number")),
        }
    }

    fn model(&self) -> Result<Model, String> {
        let model = match self.values.get("config") {
            None => Model::thesis(),
            Some(path) => Model::from_file(std::path::Path::new(path)).map_err(|e| e.to_string())?,
        };
        Ok(match self.values.get("convention") {
            None => model,
            Some(c) => model.with_convention(Convention::parse(c).map_err(|e| format!("--convention: {e}"))?),
        })
    }

    fn joints(&self, model: &Model, key: &str) -> Result<Option<JointVector>, String> {
        let _ = model;
        Ok(self.list(key, 8)?.map(|v| JointVector::from_slice(&v).expect("length checked")))
    }

    fn check_known(&self, allowed: &[&str]) -> Result<(), String> {
        for k in self.values.keys().chain(self.flags.iter()) {
            if !allowed.contains(&k.as_str()) {
                return Err(format!("{}: unknown option --{k}", self.command));
            }
        }
        Ok(())
    }
}

fn point(v: &nalgebra::Vector3<f64>) -> Value {
    json!([v.x, v.y, v.z])
}

fn fk(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "config", "convention"])?;
    let model = args.model()?;
    let q = args.joints(&model, "q")?.ok_or("--q is required (8 comma-separated joint angles)")?;
    let mut kin = Kinematics::new();
    chain::forward_kinematics(&model, &mut kin, &q);
    let mut joints = Map::new();
    for side in Side::BOTH {
        for p in LegPoint::ALL {
            joints.insert(format!("{}_{}", side.name(), p.name()), point(&kin.point(side, p)));
        }
    }
    let mut coms = Map::new();
    let mut orientations = Map::new();
    for link in Link::ALL {
        coms.insert(link.name().into(), point(&kin.link_com[link as usize]));
        orientations.insert(link.name().into(), json!(so3::quaternion_xyzw(&kin.link_rotation[link as usize])));
    }
    Ok(json!({
        "convention": model.convention.name(),
        "joints": joints,
        "link_coms": coms,
        "link_orientations": orientations,
        "com": point(&kin.com),
        "total_mass": model.total_mass,
    }))
}

fn pendulum_forces(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "qd", "qdd", "mass", "g", "config"])?;
    let model = args.model()?;
    let coords = |key: &str| -> Result<PendulumCoords, String> {
        Ok(PendulumCoords::from_array(args.required(key, 5)?.try_into().expect("length checked")))
    };
    let (q, qd, qdd) = (coords("q")?, coords("qd")?, coords("qdd")?);
    let mass = args.number("mass")?.unwrap_or(model.total_mass);
    let g = args.number("g")?.unwrap_or(model.gravity);
    let f = checked_generalized_forces(&q, &qd, &qdd, mass, g).map_err(|e| e.to_string())?;
    Ok(json!({"F_x": f.f_x, "F_y": f.f_y, "Q_alpha": f.q_alpha, "Q_phi": f.q_phi, "F_l": f.f_l}))
}

fn torques(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "qd", "qdd", "config", "convention", "floating", "base-pose", "base-velocity", "base-acceleration"])?;
    let model = args.model()?;
    let q = args.joints(&model, "q")?.ok_or("--q is required (8 comma-separated joint angles)")?;
    let qd = args.joints(&model, "qd")?.unwrap_or(JointVector::ZERO);
    let qdd = args.joints(&model, "qdd")?.unwrap_or(JointVector::ZERO);
    let mut ws = DynamicsWorkspace::new();
    let floating = args.flags.iter().any(|f| f == "floating");
    let base_given = ["base-pose", "base-velocity", "base-acceleration"].iter().find(|k| args.values.contains_key(**k));
    if let (false, Some(k)) = (floating, base_given) {
        return Err(format!("--{k} needs --floating"));
    }
    let named = |tau: &JointVector| {
        let mut m = Map::new();
        for (i, name) in model.joint_names().iter().enumerate() {
            m.insert(name.clone(), json!(tau[i]));
        }
        Value::Object(m)
    };
    if floating {
        let pose = args.list("base-pose", 7)?.unwrap_or_else(|| vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
        let base = BaseState {
            position: [pose[0], pose[1], pose[2]],
            orientation: [pose[3], pose[4], pose[5], pose[6]],
            velocity: args.list("base-velocity", 6)?.map(|v| v.try_into().unwrap()).unwrap_or([0.0; 6]),
            acceleration: args.list("base-acceleration", 6)?.map(|v| v.try_into().unwrap()).unwrap_or([0.0; 6]),
        };
        let (tau, wrench) = inverse_dynamics_floating(&model, &mut ws, &base, &q, &qd, &qdd).map_err(|e| e.to_string())?;
        Ok(json!({"tau": named(&tau), "base_wrench": wrench}))
    } else {
        let tau = inverse_dynamics(&model, &mut ws, &q, &qd, &qdd).map_err(|e| e.to_string())?;
        Ok(json!({"tau": named(&tau)}))
    }
}

fn render(args: &Args) -> Result<String, String> {
    args.check_known(&["q", "config", "convention", "stance", "pivot", "output"])?;
    let model = args.model()?;
    let q = args.joints(&model, "q")?.ok_or("--q is required (8 comma-separated joint angles)")?;
    let output = args.values.get("output").ok_or("-o FILE.svg is required")?;
    let stance = Stance::parse(args.values.get("stance").map(String::as_str).unwrap_or("auto")).map_err(|e| format!("--{e}"))?;
    let pivot = Pivot::parse(args.values.get("pivot").map(String::as_str).unwrap_or("foot_centre")).map_err(|e| format!("--{e}"))?;
    let mut kin = Kinematics::new();
    chain::forward_kinematics(&model, &mut kin, &q);
    let pendulum = robot_pendulum(&kin, stance, pivot).ok();
    let title = format!("{} ({} convention), q = {:?}", model.description.name, model.convention.name(), q.0);
    std::fs::write(output, render::svg(&kin, pendulum.as_ref(), &title)).map_err(|e| format!("cannot write {output}: {e}"))?;
    Ok(format!("wrote {output}"))
}

fn run(raw: Vec<String>) -> Result<String, String> {
    if raw.is_empty() || raw[0] == "--help" || raw[0] == "-h" || raw[0] == "help" {
        return Ok(USAGE.to_string());
    }
    let args = parse_args(raw)?;
    if args.flags.iter().any(|f| f == "help") {
        return Ok(USAGE.to_string());
    }
    let out = match args.command.as_str() {
        "fk" => fk(&args)?,
        "pendulum-forces" => pendulum_forces(&args)?,
        "torques" => torques(&args)?,
        "urdf" => {
            args.check_known(&["config", "frame-prefix", "base-frame"])?;
            let prefix = args.values.get("frame-prefix").map(String::as_str).unwrap_or("");
            let root = args.values.get("base-frame").map(String::as_str).unwrap_or("pelvis");
            return Ok(urdf::urdf(&args.model()?, prefix, root));
        }
        "render" => return render(&args),
        "config" => {
            args.check_known(&["config", "convention"])?;
            return Ok(args.model()?.description.to_yaml());
        }
        other => return Err(format!("unknown command '{other}' (commands: fk, pendulum-forces, torques, urdf, render, config; see biped --help)")),
    };
    Ok(serde_json::to_string_pretty(&out).expect("JSON values serialise"))
}

fn main() -> ExitCode {
    match run(std::env::args().skip(1).collect()) {
        Ok(text) => {
            use std::io::Write;
            // A closed pipe (`biped fk … | head`) is the reader's choice, not an error.
            let mut out = std::io::stdout().lock();
            let _ = writeln!(out, "{text}").and_then(|_| out.flush());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("biped: error: {e}");
            ExitCode::from(2)
        }
    }
}
