//! `biped`: the model library on the command line. JSON on stdout; on bad input a
//! one-line error on stderr and exit status 2.

use biped_model::thesis::pendulum::{checked_generalized_forces, robot_pendulum, PendulumCoords, Pivot, Stance};
use biped_model::{thesis::render, urdf_export};
use biped_model::urdf_import::robot_from_urdf_file;
use biped_model::contact_inverse_dynamics::{Contact, ContactKind, Sole};
use biped_model::frame_jacobian::Reference;
use biped_model::{centroidal_momentum_rate, contact_inverse_dynamics, contact_qp, frame_jacobian};
use biped_model::{thesis::chain, inverse_dynamics, kinematics, so3, BaseState, Convention, Data, JointVector, Kinematics, LegPoint, Link, Model, Robot, Side};
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::process::ExitCode;

const USAGE: &str = "\
usage: biped <command> [options]

commands:
  fk               --q Q1,...,Q8 [--config FILE] [--convention thesis|chained]
                   joint points, link CoMs and orientations, whole-body CoM (pelvis frame)
  fk               --config ROBOT.urdf --q NAME=VALUE,...
                   every URDF link's position and orientation (x,y,z,w), the CoM (root link
                   included) and the mass, in the root link's frame
  info             [--config FILE]   joints in model order (type, axis, limits), links with
                   masses, total mass, links merged into their moving parent
  pendulum-forces  --q x,y,alpha,phi,l --qd ... --qdd ... [--mass M] [--g G] [--config FILE]
                   generalized forces F_x, F_y, Q_alpha, Q_phi, F_l (corrected eqs 107-111)
  torques          --q Q1,...,Q8 [--qd ...] [--qdd ...] [--config FILE|ROBOT.urdf]
                   [--floating --base-pose x,y,z,qx,qy,qz,qw --base-velocity vx,vy,vz,wx,wy,wz
                    --base-acceleration ax,ay,az,alx,aly,alz]
                   joint torques by recursive Newton-Euler (pelvis fixed, or floating)
                   [--contacts A[,B:point...] [--mu MU] [--sole LENGTH,WIDTH]]  (with --floating)
                   the joint torques with the contacts carrying the base, and each contact's
                   wrench (force, torque, cop) in its frame; flat contacts unless NAME:point;
                   --mu / --sole: unilateral contacts, friction pyramid, CoP inside the sole
  momentum         --config ROBOT.urdf --q ... [--qd ...] [--qdd ...] [--floating --base-pose ...
                   --base-velocity ... --base-acceleration ...]
                   centroidal momentum about the CoM (linear, angular) and its rate
                   (linear_rate, angular_rate): root frame with the root at rest, or world frame
  jacobian         --config ROBOT.urdf --frame LINK --reference local|world|local_world_aligned
                   --q ... [--floating --base-pose ...]
                   the frame's 6 x nv Jacobian (linear rows first), columns named
  urdf             [--config FILE] [--frame-prefix PREFIX] [--base-frame NAME]
                   URDF of the chained model (same links, joints and tree as the node's TF)
  render           --q Q1,...,Q8 -o FILE.svg [--config FILE] [--convention thesis|chained]
                   [--stance auto|left|right] [--pivot foot_centre|ankle|toe]
                   front and side views: links, joints, CoM (red), pendulum pivot and leg
  config           [--config FILE]   print the (validated) robot description as YAML
  bag              IN.mcap -o OUT.mcap [--config FILE] [--params FILE] [--plot RUN.svg]
                   a rosbag2 MCAP recording through the node: every output topic into
                   OUT.mcap, and a picture of the run (biped bag --help)

Joint values: NAME=VALUE,... (joints not named are 0), or bare values in the model order
(`biped info`; for the thesis robot θ1..θ8: right_hip_pitch, right_hip_roll, right_knee,
right_ankle, left_...). Angles in rad (a continuous joint too), prismatic joints in m. With mimic joints
(docs/urdf.md) the joints are the independent ones; a mimic joint follows its joint
unless named itself, and \"tau\" holds the independent joints' generalized forces.
--config takes a URDF (*.urdf, or text starting with '<') or a YAML robot description;
without it the embedded thesis robot is used. Gravity 9.80665 m/s^2 along -z of the root
unless the description says otherwise.";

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

    /// The URDF robot of `--config`, if it names one.
    fn urdf_robot(&self) -> Result<Option<Robot>, String> {
        let Some(path) = self.values.get("config") else { return Ok(None) };
        if !is_urdf(std::path::Path::new(path)) {
            return Ok(None);
        }
        if self.values.contains_key("convention") {
            return Err("--convention applies to the thesis robot's YAML descriptions, not to a URDF".into());
        }
        let robot = robot_from_urdf_file(std::path::Path::new(path)).map_err(|e| e.to_string())?;
        // What the engine kept but the user should know, once, apart from the JSON.
        for w in &robot.warnings {
            eprintln!("biped: warning: {w}");
        }
        Ok(Some(robot))
    }

    /// The general tree of any `--config` (a YAML description's tree in the chained convention).
    fn robot(&self) -> Result<Robot, String> {
        match self.urdf_robot()? {
            Some(r) => Ok(r),
            None => {
                let model = self.model()?;
                if model.convention == Convention::Thesis {
                    return Err(biped_model::Error::NeedsChainedConvention.to_string());
                }
                Ok(model.robot)
            }
        }
    }

    /// Joint values by name (NAME=VALUE,...: a full joint vector, mimic joints following
    /// their primaries unless named) or bare values in model order (the independent joints).
    fn joint_values(&self, robot: &Robot, key: &str) -> Result<Option<Vec<f64>>, String> {
        let Some(text) = self.values.get(key) else { return Ok(None) };
        let mut out = vec![0.0; robot.njoints()];
        let items: Vec<&str> = text.split(',').map(str::trim).filter(|s| !s.is_empty()).collect();
        let number = |s: &str, what: &str| -> Result<f64, String> {
            let v = s.parse::<f64>().map_err(|_| format!("--{key}: '{s}' is not a number ({what})"))?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("--{key}: '{s}' is not finite ({what})"))
            }
        };
        if items.iter().any(|s| s.contains('=')) {
            let mut pairs = Vec::new();
            for item in &items {
                let (name, value) = item.split_once('=').ok_or_else(|| format!("--{key}: '{item}' is not NAME=VALUE (do not mix names and bare values)"))?;
                let name = name.trim();
                let v = number(value.trim(), &format!("joint '{name}'"))?;
                pairs.push((name, v));
            }
            robot.joint_values_from_pairs(&pairs, &format!("--{key}"), key == "q", &mut out).map_err(|e| format!("--{key}: {e}"))?;
        } else {
            let values = self.list(key, robot.nv()).map_err(|e| {
                if e.contains("expected") {
                    format!("{e} (in model order, see biped info; or NAME=VALUE pairs)")
                } else {
                    e
                }
            })?;
            out = values.expect("the key is present");
        }
        Ok(Some(out))
    }

    fn model(&self) -> Result<Model, String> {
        let model = match self.values.get("config") {
            None => Model::thesis(),
            Some(path) => {
                let model = Model::from_file(std::path::Path::new(path)).map_err(|e| e.to_string())?;
                for w in &model.robot.warnings {
                    eprintln!("biped: warning: {w}");
                }
                model
            }
        };
        Ok(match self.values.get("convention") {
            None => model,
            Some(c) => model.with_convention(Convention::parse(c).map_err(|e| format!("--convention: {e}"))?),
        })
    }

    /// θ1…θ8 of the thesis robot: bare values in θ order or NAME=VALUE pairs.
    fn joints(&self, model: &Model, key: &str) -> Result<Option<JointVector>, String> {
        Ok(self.joint_values(&model.robot, key)?.map(|v| JointVector::from_slice(&v).expect("the thesis tree has 8 joints")))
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

fn is_urdf(path: &std::path::Path) -> bool {
    if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("urdf")) {
        return true;
    }
    // Anything else is YAML unless it opens like XML; read no more than a few bytes (the
    // file may be a FIFO or huge: the reader proper checks that).
    use std::io::Read;
    let mut head = [0u8; 64];
    let n = std::fs::File::open(path).ok().filter(|f| f.metadata().is_ok_and(|m| m.is_file())).and_then(|mut f| f.read(&mut head).ok()).unwrap_or(0);
    head[..n].iter().find(|b| !b.is_ascii_whitespace()) == Some(&b'<')
}

fn transform_json(t: &biped_model::Transform) -> Value {
    json!({"position": [t.translation.x, t.translation.y, t.translation.z], "orientation": t.quaternion_xyzw()})
}

/// Every link's pose, the CoM and the mass of any tree (root link frame).
fn fk_tree(args: &Args, robot: &Robot) -> Result<Value, String> {
    let q = args.joint_values(robot, "q")?.ok_or("--q is required (NAME=VALUE,... or values in model order)")?;
    let mut data = Data::without_mass_matrices(robot);
    kinematics::forward_kinematics(robot, &mut data, &q).map_err(|e| e.to_string())?;
    kinematics::update_link_poses(robot, &mut data);
    let mut links = Map::new();
    for (link, pose) in robot.links.iter().zip(&data.link_pose) {
        links.insert(link.name.clone(), transform_json(pose));
    }
    Ok(json!({"links": links, "com": point(&data.com), "mass": robot.total_mass}))
}

fn info(args: &Args) -> Result<Value, String> {
    args.check_known(&["config", "convention"])?;
    let robot = args.robot()?;
    let joints: Vec<Value> = robot
        .joints
        .iter()
        .map(|j| {
            let limits = j.limits.map(|l| json!({"lower": l.lower, "upper": l.upper, "effort": l.effort, "velocity": l.velocity}));
            let mimic = j.mimic.as_ref().map(|m| json!({"joint": m.joint, "multiplier": m.multiplier, "offset": m.offset}));
            json!({"name": j.name, "type": j.kind.name(), "axis": [j.axis.x, j.axis.y, j.axis.z], "limits": limits,
                   "parent": j.parent_link, "child": j.child_link, "mimic": mimic})
        })
        .collect();
    let links: Vec<Value> = robot
        .links
        .iter()
        .map(|l| json!({"name": l.name, "mass": l.inertial.mass, "merged_into": if l.merged { Some(robot.bodies[l.body].name.clone()) } else { None }}))
        .collect();
    let merged: Map<String, Value> = robot.merged_links().map(|(l, b)| (l.to_string(), json!(b))).collect();
    // Each mimic joint with the joint it follows and, chains resolved, the independent
    // joint whose coordinate drives it: q = multiplier · q[follows] + offset.
    let mimic: Map<String, Value> = robot
        .mimic
        .mimic_joints()
        .map(|(j, dof, m, o)| {
            let spec = robot.joints[j].mimic.as_ref().expect("a resolved mimic joint has its <mimic>");
            let primary = &robot.joints[robot.mimic.joint_of(dof)].name;
            (robot.joints[j].name.clone(), json!({"follows": spec.joint, "multiplier": spec.multiplier, "offset": spec.offset,
                "independent": primary, "independent_multiplier": m, "independent_offset": o}))
        })
        .collect();
    let independent: Vec<&str> = robot.dof_names().collect();
    Ok(json!({
        "name": robot.name,
        "root": robot.root_link(),
        "joints": joints,
        "links": links,
        "total_mass": robot.total_mass,
        "merged": merged,
        "gravity": robot.gravity,
        "mimic": mimic,
        "independent_joints": independent,
    }))
}

fn fk(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "config", "convention"])?;
    if let Some(robot) = args.urdf_robot()? {
        return fk_tree(args, &robot);
    }
    let model = args.model()?;
    let q = args.joints(&model, "q")?.ok_or("--q is required (8 comma-separated joint angles)")?;
    let mut kin = Kinematics::new();
    chain::forward_kinematics(&model, &mut kin, &q);
    let mut joints = Map::new();
    for side in Side::THESIS_ORDER {
        for p in LegPoint::ALL {
            joints.insert(format!("{}_{}", side.name(), p.name()), point(&kin.point(side, p)));
        }
    }
    let mut coms = Map::new();
    let mut orientations = Map::new();
    for link in Link::ALL {
        coms.insert(link.name().into(), point(&kin.link_com[link]));
        orientations.insert(link.name().into(), json!(so3::quaternion_xyzw(&kin.link_rotation[link])));
    }
    Ok(json!({
        "convention": model.convention.name(),
        "joints": joints,
        "link_coms": coms,
        "link_orientations": orientations,
        "com": point(&kin.com),
        "total_mass": model.total_mass(),
    }))
}

fn pendulum_forces(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "qd", "qdd", "mass", "g", "config"])?;
    let model = args.model()?;
    let coords = |key: &str| -> Result<PendulumCoords, String> {
        Ok(PendulumCoords::from_array(args.required(key, 5)?.try_into().expect("length checked")))
    };
    let (q, qd, qdd) = (coords("q")?, coords("qd")?, coords("qdd")?);
    let mass = args.number("mass")?.unwrap_or(model.total_mass());
    let g = args.number("g")?.unwrap_or(model.gravity());
    let f = checked_generalized_forces(&q, &qd, &qdd, mass, g).map_err(|e| e.to_string())?;
    Ok(json!({"F_x": f.f_x, "F_y": f.f_y, "Q_alpha": f.q_alpha, "Q_phi": f.q_phi, "F_l": f.f_l}))
}

fn torques(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "qd", "qdd", "config", "convention", "floating", "base-pose", "base-velocity", "base-acceleration", "contacts", "mu", "sole"])?;
    let robot = args.robot()?;
    let q = args.joint_values(&robot, "q")?.ok_or("--q is required (NAME=VALUE,... or values in model order)")?;
    let zeros = vec![0.0; robot.nv()];
    let qd = args.joint_values(&robot, "qd")?.unwrap_or_else(|| zeros.clone());
    let qdd = args.joint_values(&robot, "qdd")?.unwrap_or_else(|| zeros.clone());
    let mut data = Data::without_mass_matrices(&robot);
    let floating = args.flags.iter().any(|f| f == "floating");
    let base_given = ["base-pose", "base-velocity", "base-acceleration"].iter().find(|k| args.values.contains_key(**k));
    if let (false, Some(k)) = (floating, base_given) {
        return Err(format!("--{k} needs --floating"));
    }
    if floating {
        let base = base_state(args)?;
        if let Some(list) = args.values.get("contacts") {
            return contact_torques(args, &robot, &mut data, &base, list, &q, &qd, &qdd);
        }
        let wrench = inverse_dynamics::rnea_floating(&robot, &mut data, &base, &q, &qd, &qdd).map_err(|e| e.to_string())?;
        Ok(json!({"tau": named(&robot, &data), "base_wrench": wrench}))
    } else {
        if let Some(k) = ["contacts", "mu", "sole"].iter().find(|k| args.values.contains_key(**k)) {
            return Err(format!("--{k} needs --floating (the contacts carry a free-floating base)"));
        }
        inverse_dynamics::rnea(&robot, &mut data, &q, &qd, &qdd).map_err(|e| e.to_string())?;
        Ok(json!({"tau": named(&robot, &data)}))
    }
}

fn named(robot: &Robot, data: &Data) -> Value {
    let mut m = Map::new();
    // The independent joints' generalized forces (a mimic joint's effort is in its primary's).
    for (name, tau) in robot.dof_names().zip(data.tau.iter()) {
        m.insert(name.to_string(), json!(tau));
    }
    Value::Object(m)
}

/// --base-pose, --base-velocity, --base-acceleration (defaults: identity, at rest).
fn base_state(args: &Args) -> Result<BaseState, String> {
    let pose = args.list("base-pose", 7)?.unwrap_or_else(|| vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]);
    let base = BaseState {
        position: [pose[0], pose[1], pose[2]],
        orientation: [pose[3], pose[4], pose[5], pose[6]],
        velocity: args.list("base-velocity", 6)?.map(|v| v.try_into().unwrap()).unwrap_or([0.0; 6]),
        acceleration: args.list("base-acceleration", 6)?.map(|v| v.try_into().unwrap()).unwrap_or([0.0; 6]),
    };
    Ok(base)
}

/// Joint torques with the contacts carrying the base, and each contact's wrench.
#[allow(clippy::too_many_arguments)]
fn contact_torques(args: &Args, robot: &Robot, data: &mut Data, base: &BaseState, list: &str, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<Value, String> {
    let mu = args.number("mu")?;
    let sole = match args.list("sole", 2)? {
        Some(s) => Some(Sole { length: s[0], width: s[1] }),
        None => None,
    };
    let mut contacts = Vec::new();
    for item in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (name, kind) = match item.split_once(':') {
            None => (item, "flat"),
            Some((n, k)) => (n.trim(), k.trim()),
        };
        let frame = robot.frame(name).map_err(|e| format!("--contacts: {e}"))?;
        let contact = match kind {
            "flat" => Contact { sole, ..Contact::flat(frame) },
            "point" => Contact::point(frame),
            other => return Err(format!("--contacts: '{other}' in '{item}' is not a contact kind (flat or point)")),
        };
        contacts.push(contact);
    }
    if contacts.is_empty() {
        return Err("--contacts: no contact named (LINK[,LINK...], a point foot as LINK:point)".into());
    }
    if sole.is_some() && contacts.iter().all(|c| c.kind == ContactKind::Point) {
        return Err("--sole: every contact is a point contact (a sole applies to flat contacts only)".into());
    }
    let mut out = Map::new();
    if mu.is_some() || sole.is_some() {
        let report = contact_qp::contact_inverse_dynamics_qp(robot, data, base, q, qd, qdd, &contacts, mu).map_err(|e| e.to_string())?;
        out.insert("tau".into(), named(robot, data));
        out.insert("solver".into(), json!({"iterations": report.iterations}));
    } else {
        contact_inverse_dynamics::contact_inverse_dynamics(robot, data, base, q, qd, qdd, &contacts).map_err(|e| e.to_string())?;
        out.insert("tau".into(), named(robot, data));
    }
    let mut wrenches = Map::new();
    for (c, w) in contacts.iter().zip(&data.contact_wrench) {
        // The centre of pressure of a flat contact pushing on the ground, in its sole plane.
        let cop = (c.kind == ContactKind::Flat && w.linear.z > 1e-9 * robot.total_mass * robot.gravity)
            .then(|| json!([-w.angular.y / w.linear.z, w.angular.x / w.linear.z, 0.0]));
        wrenches.insert(robot.links[c.frame].name.clone(), json!({"force": point(&w.linear), "torque": point(&w.angular), "cop": cop}));
    }
    out.insert("contacts".into(), Value::Object(wrenches));
    Ok(Value::Object(out))
}

fn momentum(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "qd", "qdd", "config", "convention", "floating", "base-pose", "base-velocity", "base-acceleration"])?;
    let robot = args.robot()?;
    let q = args.joint_values(&robot, "q")?.ok_or("--q is required (NAME=VALUE,... or values in model order)")?;
    let zeros = vec![0.0; robot.nq()];
    let qd = args.joint_values(&robot, "qd")?.unwrap_or_else(|| zeros.clone());
    let qdd = args.joint_values(&robot, "qdd")?.unwrap_or_else(|| zeros.clone());
    let mut data = Data::new(&robot);
    if args.flags.iter().any(|f| f == "floating") {
        let base = base_state(args)?;
        centroidal_momentum_rate::centroidal_momentum_rate_floating(&robot, &mut data, &base, &q, &qd, &qdd).map_err(|e| e.to_string())?;
    } else {
        no_base_without_floating(args)?;
        centroidal_momentum_rate::centroidal_momentum_rate(&robot, &mut data, &q, &qd, &qdd).map_err(|e| e.to_string())?;
    }
    let (h, hd) = (&data.centroidal_momentum, &data.centroidal_momentum_rate);
    Ok(json!({"linear": point(&h.linear), "angular": point(&h.angular), "linear_rate": point(&hd.linear), "angular_rate": point(&hd.angular)}))
}

fn no_base_without_floating(args: &Args) -> Result<(), String> {
    match ["base-pose", "base-velocity", "base-acceleration"].iter().find(|k| args.values.contains_key(**k)) {
        Some(k) => Err(format!("--{k} needs --floating")),
        None => Ok(()),
    }
}

fn jacobian(args: &Args) -> Result<Value, String> {
    args.check_known(&["q", "config", "convention", "frame", "reference", "floating", "base-pose"])?;
    let robot = args.robot()?;
    let q = args.joint_values(&robot, "q")?.ok_or("--q is required (NAME=VALUE,... or values in model order)")?;
    let name = args.values.get("frame").ok_or("--frame is required (a link name, see biped info)")?;
    let frame = robot.frame(name).map_err(|e| format!("--frame: {e}"))?;
    let reference_name = args.values.get("reference").ok_or("--reference is required (local, world or local_world_aligned)")?;
    let reference = Reference::parse(reference_name).map_err(|e| format!("--{e}"))?;
    let mut data = Data::new(&robot);
    let mut columns: Vec<String> = Vec::new();
    let matrix = if args.flags.iter().any(|f| f == "floating") {
        let base = base_state(args)?.pose().map_err(|e| e.to_string())?;
        frame_jacobian::frame_jacobian_floating(&robot, &mut data, &base, frame, reference, &q).map_err(|e| e.to_string())?;
        columns.extend(["base_vx", "base_vy", "base_vz", "base_wx", "base_wy", "base_wz"].map(String::from));
        &data.frame_jacobian_floating
    } else {
        no_base_without_floating(args)?;
        frame_jacobian::frame_jacobian(&robot, &mut data, frame, reference, &q).map_err(|e| e.to_string())?;
        &data.frame_jacobian
    };
    columns.extend(robot.dof_names().map(String::from));
    let rows: Vec<Value> = (0..6).map(|r| json!(matrix.row(r).iter().collect::<Vec<_>>())).collect();
    Ok(json!({"frame": name, "reference": reference.name(), "columns": columns, "matrix": rows}))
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
        "momentum" => momentum(&args)?,
        "jacobian" => jacobian(&args)?,
        "info" => info(&args)?,
        "urdf" => {
            args.check_known(&["config", "frame-prefix", "base-frame"])?;
            let prefix = args.values.get("frame-prefix").map(String::as_str).unwrap_or("");
            let root = args.values.get("base-frame").map(String::as_str).unwrap_or("pelvis");
            return Ok(urdf_export::urdf(&args.model()?, prefix, root));
        }
        "render" => return render(&args),
        "config" => {
            args.check_known(&["config", "convention"])?;
            return Ok(args.model()?.description.to_yaml());
        }
        other => return Err(format!("unknown command '{other}' (commands: fk, info, momentum, jacobian, pendulum-forces, torques, urdf, render, config, bag; see biped --help)")),
    };
    Ok(serde_json::to_string_pretty(&out).expect("JSON values serialise"))
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    // `bag` takes a file name without an option before it: its own command line
    let result = match args.first().map(String::as_str) {
        Some("bag") => biped_dynamics::bag::main(&args[1..]),
        _ => run(args),
    };
    match result {
        Ok(text) => {
            use std::io::Write;
            let mut out = std::io::stdout().lock();
            match writeln!(out, "{text}").and_then(|_| out.flush()) {
                Ok(()) => ExitCode::SUCCESS,
                // A closed pipe (`biped fk … | head`) is the reader's choice, not an error.
                Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::SUCCESS,
                // A full disk is: the output is incomplete.
                Err(e) => {
                    eprintln!("biped: error: cannot write the output: {e}");
                    ExitCode::from(1)
                }
            }
        }
        Err(e) => {
            // One line whatever the input held (a link name with a newline).
            eprintln!("biped: error: {}", biped_dynamics::logging::printable(&e));
            ExitCode::from(2)
        }
    }
}
