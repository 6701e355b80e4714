//! `biped bag`: a rosbag2 MCAP recording through the node's per-message work
//! ([`crate::node::offline`]), every output topic written into a new MCAP file as ROS 2
//! messages (CDR, with their ros2msg schemas), and optionally an SVG picture of the run.
//!
//! The input is read as the node would have received it: the JointStates in log-time
//! order, each with the latest Imu (with `use_imu`) and the latest wrench of each foot
//! (with `foot_wrenches`) recorded before it. The
//! outputs keep the input's log and publish times, so that a player replays them at the
//! moments the node would have published them. Nothing is left at OUT (or the plot's
//! path) unless the whole run succeeded: both are written to temporary files beside
//! their destination and renamed at the end.

pub mod plot;
pub mod schema;

use crate::msgs::{Imu, InWrenchStamped, JointState, Time};
use crate::node::hot::{pulling_line, stale_line};
use crate::node::offline::{Offline, Sample, Sink, Topic};
use crate::params::{params_from_file, read_params_file, ParameterValue};
use byteorder::{BigEndian, LittleEndian};
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::json;
use std::collections::{BTreeMap, HashMap};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

pub const USAGE: &str = "\
usage: biped bag IN.mcap -o OUT.mcap [--config ROBOT.urdf|ROBOT.yaml] [--params PARAMS.yaml]
                 [--plot RUN.svg] [--joint-states TOPIC]

Runs the JointStates of a rosbag2 MCAP recording (and its Imus, with use_imu, and the
feet's WrenchStamped on left_foot/wrench and right_foot/wrench, with foot_wrenches), in
log-time order, through the node's computation, with the node's parameters, and writes every topic the node publishes
into OUT.mcap (CDR with ros2msg schemas: Foxglove, PlotJuggler, `ros2 bag play`).
  --joint-states TOPIC  the JointState topic (default: /joint_states, or the one topic
                        named .../joint_states); the outputs are named in its namespace
  --params FILE         a ROS parameter file, as the node's --params-file
  --config FILE         the robot (URDF or YAML), as the node's config_file parameter;
                        without it and without a robot in --params: the robot_description
                        recorded in IN, else the embedded thesis robot
  --plot FILE.svg       CoM, capture point and ZMP against time and on the ground plane
                        with the support polygon; the balance margins against time
Prints a JSON summary on stdout; on bad input one line on stderr, exit status 2, and no
output file.";

/// The command line of `biped bag`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Options {
    pub input: PathBuf,
    pub output: PathBuf,
    pub config: Option<String>,
    pub params: Option<String>,
    pub plot: Option<PathBuf>,
    pub joint_states: Option<String>,
}

impl Options {
    pub fn parse(args: &[String]) -> Result<Options, String> {
        let mut o = Options::default();
        let mut input = None;
        let mut output = None;
        let mut it = args.iter();
        while let Some(a) = it.next() {
            let mut value = |name: &str| it.next().cloned().ok_or_else(|| format!("{name} needs a value"));
            match a.as_str() {
                "-o" | "--output" => output = Some(PathBuf::from(value(a)?)),
                "--config" => o.config = Some(value(a)?),
                "--params" => o.params = Some(value(a)?),
                "--plot" => o.plot = Some(PathBuf::from(value(a)?)),
                "--joint-states" => o.joint_states = Some(value(a)?),
                s if s.starts_with('-') => return Err(format!("unknown option '{s}' (see biped bag --help)")),
                s => {
                    if input.replace(PathBuf::from(s)).is_some() {
                        return Err(format!("more than one input file ('{s}'); see biped bag --help"));
                    }
                }
            }
        }
        o.input = input.ok_or("no input file (usage: biped bag IN.mcap -o OUT.mcap)")?;
        o.output = output.ok_or("no output file: give -o OUT.mcap")?;
        let same = |a: &Path, b: &Path| a == b || a.canonicalize().ok().is_some_and(|a| b.canonicalize().ok() == Some(a));
        if same(&o.input, &o.output) {
            return Err(format!("-o {}: the output would overwrite the input", o.output.display()));
        }
        Ok(o)
    }
}

/// CDR as ROS 2 sends it: the 4-byte encapsulation header (little endian), then the data.
fn cdr<M: Serialize>(m: &M) -> Result<Vec<u8>, String> {
    let body = cdr_encoding::to_vec::<M, LittleEndian>(m).map_err(|e| format!("cannot serialise: {e}"))?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&[0, 1, 0, 0]);
    out.extend_from_slice(&body);
    Ok(out)
}

/// A recorded CDR message of either byte order (plain CDR: what rmw_fastrtps writes).
fn from_cdr<M: DeserializeOwned>(data: &[u8]) -> Result<M, String> {
    if data.len() < 4 {
        return Err(format!("{} bytes, shorter than a CDR header", data.len()));
    }
    let body = &data[4..];
    match (data[0], data[1]) {
        (0, 1) => cdr_encoding::from_bytes::<M, LittleEndian>(body).map(|(m, _)| m),
        (0, 0) => cdr_encoding::from_bytes::<M, BigEndian>(body).map(|(m, _)| m),
        (a, b) => return Err(format!("encapsulation {a:#04x} {b:#04x} is not plain CDR")),
    }
    .map_err(|e| e.to_string())
}

/// A channel of the input: its topic, type and encodings.
#[derive(Clone, Debug)]
struct InChannel {
    topic: String,
    schema: String,
    schema_encoding: String,
    message_encoding: String,
}

impl InChannel {
    fn describe(&self) -> String {
        if self.schema.is_empty() {
            format!("'{}' ({} messages without a schema)", self.topic, self.message_encoding)
        } else {
            format!("'{}' ({})", self.topic, self.schema)
        }
    }

    /// Refuses a channel that is not `ty` in ROS 2 CDR.
    fn require(&self, ty: &str, input: &Path) -> Result<(), String> {
        if self.schema != ty {
            return Err(format!(
                "{}: topic {} is not {ty}{}",
                input.display(),
                self.describe(),
                if self.schema.is_empty() { String::new() } else { format!(" but {}", self.schema) }
            ));
        }
        if self.message_encoding != "cdr" || self.schema_encoding != "ros2msg" {
            return Err(format!(
                "{}: topic '{}' is {ty} in '{}' messages with a '{}' schema, not ROS 2's 'cdr' with 'ros2msg'",
                input.display(),
                self.topic,
                self.message_encoding,
                self.schema_encoding
            ));
        }
        Ok(())
    }
}

fn not_mcap(input: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: not a complete MCAP file (truncated, or not MCAP): {e}", input.display())
}

/// What the first pass found: every channel (by id), the messages per channel, and
/// whether the file holds its messages in log-time order (as rosbag2 writes them).
struct Scan {
    channels: BTreeMap<u16, InChannel>,
    counts: HashMap<u16, u64>,
    in_log_order: bool,
}

/// The first pass over every message.
fn scan(input: &Path, bytes: &[u8]) -> Result<Scan, String> {
    // A recording that was cut off has no footer; its last chunk may be cut too.
    mcap::read::footer(bytes).map_err(|e| not_mcap(input, format!("no footer at the end ({e})")))?;
    let mut channels = BTreeMap::new();
    let mut counts = HashMap::new();
    let (mut in_log_order, mut last) = (true, 0);
    let stream = mcap::MessageStream::new(bytes).map_err(|e| not_mcap(input, e))?;
    for m in stream {
        let m = m.map_err(|e| not_mcap(input, e))?;
        in_log_order &= m.log_time >= last;
        last = m.log_time;
        let c = &m.channel;
        *counts.entry(c.id).or_insert(0u64) += 1;
        channels.entry(c.id).or_insert_with(|| InChannel {
            topic: c.topic.clone(),
            schema: c.schema.as_ref().map(|s| s.name.clone()).unwrap_or_default(),
            schema_encoding: c.schema.as_ref().map(|s| s.encoding.clone()).unwrap_or_default(),
            message_encoding: c.message_encoding.clone(),
        });
    }
    Ok(Scan { channels, counts, in_log_order })
}

/// Calls `f(channel, log time, publish time, data)` for each message on `channels`, in
/// log-time order (messages of equal log times in file order): the order the node would
/// have received them. A file written out of order (merged, converted) is sorted in memory.
fn in_log_order(
    input: &Path,
    bytes: &[u8],
    sorted: bool,
    channels: &[u16],
    mut f: impl FnMut(u16, u64, u64, &[u8]) -> Result<(), String>,
) -> Result<(), String> {
    let stream = mcap::MessageStream::new(bytes).map_err(|e| not_mcap(input, e))?;
    if sorted {
        for m in stream {
            let m = m.map_err(|e| not_mcap(input, e))?;
            if channels.contains(&m.channel.id) {
                f(m.channel.id, m.log_time, m.publish_time, &m.data)?;
            }
        }
        return Ok(());
    }
    let mut all = Vec::new();
    for m in stream {
        let m = m.map_err(|e| not_mcap(input, e))?;
        if channels.contains(&m.channel.id) {
            all.push((m.log_time, m.publish_time, m.channel.id, m.data.into_owned()));
        }
    }
    // stable: equal log times keep the file's order
    all.sort_by_key(|m| m.0);
    for (log_time, publish_time, id, data) in all {
        f(id, log_time, publish_time, &data)?;
    }
    Ok(())
}

/// The JointState topic: the one asked for, else `/joint_states`, else the only topic
/// whose last name is `joint_states`.
fn joint_state_topic(input: &Path, channels: &BTreeMap<u16, InChannel>, asked: Option<&str>) -> Result<String, String> {
    let topics: Vec<&str> = {
        let mut t: Vec<&str> = channels.values().map(|c| c.topic.as_str()).collect();
        t.sort();
        t.dedup();
        t
    };
    let list = || if topics.is_empty() { "none".to_string() } else { topics.join(", ") };
    if let Some(t) = asked {
        let t = if t.starts_with('/') { t.to_string() } else { format!("/{t}") };
        return if topics.contains(&t.as_str()) {
            Ok(t)
        } else {
            Err(format!("{}: no topic '{t}' (its topics: {})", input.display(), list()))
        };
    }
    if topics.contains(&"/joint_states") {
        return Ok("/joint_states".into());
    }
    let named: Vec<&&str> = topics.iter().filter(|t| t.ends_with("/joint_states")).collect();
    match named.as_slice() {
        [one] => Ok(one.to_string()),
        [] => Err(format!(
            "{}: no joint_states topic (its topics: {}); name one with --joint-states",
            input.display(),
            list()
        )),
        many => Err(format!(
            "{}: several joint_states topics ({}); choose one with --joint-states",
            input.display(),
            many.iter().map(|t| t.to_string()).collect::<Vec<_>>().join(", ")
        )),
    }
}

/// Writes each output message into the MCAP file, on the channel of its topic.
struct BagSink<W: Write + std::io::Seek> {
    writer: mcap::Writer<W>,
    channels: HashMap<Topic, u16>,
    sequence: HashMap<Topic, u32>,
    counts: BTreeMap<String, u64>,
    names: HashMap<Topic, String>,
    namespace: String,
    log_time: u64,
    publish_time: u64,
    error: Option<String>,
}

impl<W: Write + std::io::Seek> BagSink<W> {
    /// The channel of `topic`, added with its schema when first written (a robot rebuilt
    /// from a new URDF may publish topics the first did not).
    fn channel(&mut self, topic: Topic) -> Result<u16, String> {
        if let Some(&id) = self.channels.get(&topic) {
            return Ok(id);
        }
        let ty = topic.type_name();
        let schema = schema::ros2msg(ty).ok_or_else(|| format!("internal: no schema for {ty}"))?;
        let sid = self.writer.add_schema(ty, "ros2msg", schema.as_bytes()).map_err(|e| e.to_string())?;
        let name = resolve(&self.namespace, topic.name());
        let cid = self.writer.add_channel(sid, &name, "cdr", &BTreeMap::new()).map_err(|e| e.to_string())?;
        self.channels.insert(topic, cid);
        self.names.insert(topic, name);
        Ok(cid)
    }
}

impl<W: Write + std::io::Seek> Sink for BagSink<W> {
    fn put<M: Serialize>(&mut self, topic: Topic, message: &M) {
        if self.error.is_some() {
            return;
        }
        let channel_id = match self.channel(topic) {
            Ok(id) => id,
            Err(e) => {
                self.error = Some(e);
                return;
            }
        };
        let seq = self.sequence.entry(topic).or_insert(0);
        *seq += 1;
        let header =
            mcap::records::MessageHeader { channel_id, sequence: *seq, log_time: self.log_time, publish_time: self.publish_time };
        match cdr(message).and_then(|data| self.writer.write_to_known_channel(&header, &data).map_err(|e| e.to_string())) {
            Ok(()) => *self.counts.entry(self.names[&topic].clone()).or_insert(0) += 1,
            Err(e) => self.error = Some(e),
        }
    }
}

/// A temporary file beside `dest`, removed unless renamed to it.
struct Pending {
    tmp: PathBuf,
    dest: PathBuf,
    done: bool,
}

impl Pending {
    fn new(dest: &Path) -> Pending {
        let name = dest.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let tmp = dest.with_file_name(format!(".{name}.partial-{}", std::process::id()));
        Pending { tmp, dest: dest.to_path_buf(), done: false }
    }

    fn commit(mut self) -> Result<(), String> {
        std::fs::rename(&self.tmp, &self.dest)
            .map_err(|e| format!("cannot move {} to {}: {e}", self.tmp.display(), self.dest.display()))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// The namespace the node would have run in for a JointState topic: its parent.
fn namespace_of(topic: &str) -> &str {
    topic.rsplit_once('/').map_or("", |(ns, _)| ns)
}

fn resolve(namespace: &str, name: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{namespace}/{name}")
    }
}

/// How many instants of the run the picture draws the support polygon at.
const POLYGON_SNAPSHOTS: u64 = 5;

fn seconds(t: &Time) -> f64 {
    t.to_nanos() as f64 * 1e-9
}

/// The picture of the run: CoM, capture point and ZMP against time, and on the ground
/// plane with the pivots (where the feet are) and the support polygon at a few instants
/// (`polygons`: when, and its vertices); with a support polygon, the balance margins
/// against time. The model's ZMP (`measured_zmp` false: from differenced accelerations)
/// can be noisy: its far outliers do not set the axes.
pub fn run_plot(
    samples: &[Sample],
    polygons: &[(Time, Vec<[f64; 3]>)],
    measured_zmp: bool,
    title: &str,
    subtitle: &str,
    frame: &str,
) -> String {
    use plot::{Panel, Series, Style};
    let t0 = samples.first().map_or(0.0, |s| seconds(&s.stamp));
    let t = |s: &Sample| seconds(&s.stamp) - t0;
    let line = |id: &str, label: &str, colour: &'static str, points: Vec<(f64, f64)>| Series {
        id: id.into(),
        label: label.into(),
        colour,
        style: Style::Line,
        points,
        robust: false,
    };
    let noisy = |s: Series| Series { robust: !measured_zmp, ..s };
    let with_zmp = samples.iter().any(|s| s.zmp.is_some());
    let mut against_time = vec![
        line("com-x", "CoM x", "#1f77b4", samples.iter().map(|s| (t(s), s.com[0])).collect()),
        line("com-y", "CoM y", "#2ca02c", samples.iter().map(|s| (t(s), s.com[1])).collect()),
        line("com-z", "CoM z", "#9467bd", samples.iter().map(|s| (t(s), s.com[2])).collect()),
        line("capture-point-x", "capture point x", "#ff7f0e", samples.iter().filter_map(|s| s.capture_point.map(|c| (t(s), c[0]))).collect()),
        line("capture-point-y", "capture point y", "#d62728", samples.iter().filter_map(|s| s.capture_point.map(|c| (t(s), c[1]))).collect()),
    ];
    if with_zmp {
        against_time.push(noisy(line("zmp-x", "ZMP x", "#8c564b", samples.iter().filter_map(|s| s.zmp.map(|z| (t(s), z[0]))).collect())));
        against_time.push(noisy(line("zmp-y", "ZMP y", "#e377c2", samples.iter().filter_map(|s| s.zmp.map(|z| (t(s), z[1]))).collect())));
    }
    let time = Panel {
        title: "against time".into(),
        x_label: "time since the first JointState (s)".into(),
        y_label: format!("position in {frame} (m)"),
        equal_aspect: false,
        series: against_time,
    };
    // the polygons first: the paths are drawn over them
    let greys = ["#2f6f4f", "#4f8f6f", "#6faf8f", "#8fcfaf", "#afdfc7"];
    let mut ground: Vec<Series> = polygons
        .iter()
        .enumerate()
        .map(|(k, (when, p))| Series {
            id: format!("support-polygon-{k}"),
            label: format!("polygon at {:.2} s", seconds(when) - t0),
            colour: greys[k % greys.len()],
            style: Style::Polygon,
            points: p.iter().map(|v| (v[0], v[1])).collect(),
            robust: false,
        })
        .collect();
    ground.push(line("com-ground", "CoM", "#1f77b4", samples.iter().map(|s| (s.com[0], s.com[1])).collect()));
    ground.push(line(
        "capture-point-ground",
        "capture point",
        "#ff7f0e",
        samples.iter().filter_map(|s| s.capture_point.map(|c| (c[0], c[1]))).collect(),
    ));
    if with_zmp {
        ground.push(Series {
            id: "zmp-ground".into(),
            label: "ZMP".into(),
            colour: "#8c564b",
            style: Style::Dots,
            points: samples.iter().filter_map(|s| s.zmp.map(|z| (z[0], z[1]))).collect(),
            robust: !measured_zmp,
        });
    }
    if samples.iter().any(|s| s.pivot.is_some()) {
        ground.push(Series {
            id: "pivot-ground".into(),
            label: "pendulum pivot".into(),
            colour: "#7f7f7f",
            style: Style::Dots,
            points: samples.iter().filter_map(|s| s.pivot.map(|p| (p[0], p[1]))).collect(),
            robust: false,
        });
    }
    let plane = Panel {
        title: "on the ground plane (seen from above)".into(),
        x_label: format!("x in {frame} (m)"),
        y_label: format!("y in {frame} (m)"),
        equal_aspect: true,
        series: ground,
    };
    let mut panels = vec![time, plane];
    if samples.iter().any(|s| s.margins.is_some()) {
        let margin = |k: usize| samples.iter().filter_map(|s| s.margins.map(|m| (t(s), m[k]))).collect();
        panels.push(Panel {
            title: "balance margins (distance inside the support polygon; negative: outside)".into(),
            x_label: "time since the first JointState (s)".into(),
            y_label: "margin (m)".into(),
            equal_aspect: false,
            series: vec![
                line("capture-point-margin", "capture point", "#ff7f0e", margin(0)),
                noisy(line("zmp-margin", "ZMP", "#8c564b", margin(1))),
            ],
        });
    }
    plot::svg(title, subtitle, &panels)
}

/// Reasons JointStates (or Imus) were not used: the count and the first message of each.
#[derive(Default)]
struct Dropped(BTreeMap<String, (u64, String)>);

impl Dropped {
    fn add(&mut self, key: &str, message: impl FnOnce() -> String) {
        let e = self.0.entry(key.to_string()).or_insert_with(|| (0, message()));
        e.0 += 1;
    }
    fn total(&self) -> u64 {
        self.0.values().map(|v| v.0).sum()
    }
}

/// Runs `biped bag`; returns the JSON summary.
pub fn run(o: &Options) -> Result<serde_json::Value, String> {
    let input = &o.input;
    let bytes = std::fs::read(input).map_err(|e| format!("cannot read {}: {e}", input.display()))?;
    let Scan { channels, counts, in_log_order: sorted } = scan(input, &bytes)?;
    let js_topic = joint_state_topic(input, &channels, o.joint_states.as_deref())?;
    for c in channels.values().filter(|c| c.topic == js_topic) {
        c.require("sensor_msgs/msg/JointState", input)?;
    }
    let js_ids: Vec<u16> = channels.iter().filter(|(_, c)| c.topic == js_topic).map(|(id, _)| *id).collect();
    let namespace = namespace_of(&js_topic).to_string();

    // The node's parameters: the file's, then --config, then the recorded URDF.
    let mut values: Vec<(String, ParameterValue)> = Vec::new();
    if let Some(path) = &o.params {
        let text = read_params_file(path)?;
        values.extend(params_from_file(&text, path, &format!("{namespace}/biped_dynamics_node"))?);
    }
    if let Some(c) = &o.config {
        values.push(("config_file".into(), ParameterValue::String(c.clone())));
        values.push(("robot_description".into(), ParameterValue::String(String::new())));
        // The node's description_source topic (a parameters file of a node reading the
        // graph's URDF): here the robot is --config's.
        values.push(("description_source".into(), ParameterValue::String("auto".into())));
    }
    let set = |name: &str| values.iter().rev().find(|(n, _)| n == name).is_some_and(|(_, v)| !matches!(v, ParameterValue::String(s) if s.trim().is_empty()) && !matches!(v, ParameterValue::NotSet));
    let mut robot_from = "parameters";
    // With the robot from the recording, a later different URDF on that topic rebuilds it
    // (the node's description_source topic).
    let (mut current_urdf, mut description_channel) = (String::new(), None::<(String, u16)>);
    if !set("config_file") && !set("robot_description") {
        robot_from = "the embedded thesis robot";
        let wanted = [resolve(&namespace, "robot_description"), "/robot_description".to_string()];
        let description = wanted.iter().find_map(|t| {
            let (&id, c) = channels.iter().find(|(_, c)| &c.topic == t)?;
            c.require("std_msgs/msg/String", input).ok()?;
            let stream = mcap::MessageStream::new(&bytes).ok()?;
            let first = stream.flatten().filter(|m| m.channel.id == id).min_by_key(|m| m.log_time)?;
            Some((t.clone(), id, first.data.into_owned()))
        });
        if let Some((topic, id, data)) = description {
            let urdf: crate::msgs::StringMsg = from_cdr(&data)
                .map_err(|e| format!("{}: the first message on '{topic}' is not a std_msgs/msg/String: {e}", input.display()))?;
            current_urdf = urdf.data.clone();
            values.push(("robot_description".into(), ParameterValue::String(urdf.data)));
            values.push(("description_source".into(), ParameterValue::String("auto".into())));
            robot_from = "the recorded robot_description";
            description_channel = Some((topic, id));
        }
    }
    let (mut offline, warnings) = Offline::new(&values).map_err(|e| format!("{}: {e}", input.display()))?;
    // The node's other inputs, under the names it would resolve in that namespace.
    let ids_of = |topic: &str, ty: &str, why: &str| -> Result<Vec<u16>, String> {
        let ids: Vec<u16> = channels.iter().filter(|(_, c)| c.topic == topic).map(|(id, _)| *id).collect();
        if ids.is_empty() {
            return Err(format!("{}: {why} but there is no '{topic}' topic", input.display()));
        }
        for id in &ids {
            channels[id].require(ty, input)?;
        }
        Ok(ids)
    };
    let imu_topic = resolve(&namespace, "imu");
    let imu_ids = match offline.uses_imu() {
        true => ids_of(&imu_topic, "sensor_msgs/msg/Imu", "use_imu is true")?,
        false => Vec::new(),
    };
    let wrench_topics = ["left_foot/wrench", "right_foot/wrench"].map(|t| resolve(&namespace, t));
    let mut wrench_ids = [Vec::new(), Vec::new()];
    if offline.uses_wrenches() {
        for (ids, topic) in wrench_ids.iter_mut().zip(&wrench_topics) {
            *ids = ids_of(topic, "geometry_msgs/msg/WrenchStamped", "foot_wrenches is true")?;
        }
    }
    // The output, written beside its destination.
    let pending = Pending::new(&o.output);
    let file = std::fs::File::create(&pending.tmp).map_err(|e| format!("cannot create {}: {e}", pending.tmp.display()))?;
    let cannot_write = |e: &dyn std::fmt::Display| format!("cannot write {}: {e}", o.output.display());
    let writer = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("biped bag ", env!("CARGO_PKG_VERSION")))
        .create(BufWriter::new(file))
        .map_err(|e| cannot_write(&e))?;
    let mut sink = BagSink {
        writer,
        channels: HashMap::new(),
        sequence: HashMap::new(),
        counts: BTreeMap::new(),
        names: HashMap::new(),
        namespace: namespace.clone(),
        log_time: 0,
        publish_time: 0,
        error: None,
    };
    for t in offline.topics() {
        sink.channel(t).map_err(|e| cannot_write(&e))?;
    }

    let mut dropped = Dropped::default();
    let mut imu_dropped = Dropped::default();
    let mut wrench_dropped = Dropped::default();
    let mut wrench_warned = Dropped::default();
    let (mut received, mut processed, mut imus, mut not_increasing) = (0u64, 0u64, 0u64, 0u64);
    let mut wrenches = [0u64; 2];
    let mut samples = Vec::new();
    // The support polygon at a few instants, evenly spread over the JointStates.
    let js_count: u64 = counts.iter().filter(|(id, _)| js_ids.contains(id)).map(|(_, n)| n).sum();
    let snapshot_at = |k: u64| (k * js_count.saturating_sub(1)) / (POLYGON_SNAPSHOTS - 1);
    let mut polygons: Vec<(Time, Vec<[f64; 3]>)> = Vec::new();
    let mut next_snapshot = 0;
    let mut first = true;
    let description_id = description_channel.as_ref().map(|(_, id)| *id);
    let (mut descriptions, mut rebuilds, mut description_refused) = (0u64, 0u64, Dropped::default());
    let wanted: Vec<u16> =
        js_ids.iter().chain(&imu_ids).chain(wrench_ids.iter().flatten()).chain(&description_id).copied().collect();
    let max_age = offline.foot_wrench_max_age();
    in_log_order(input, &bytes, sorted, &wanted, |id, log_time, publish_time, data| {
        if Some(id) == description_id {
            descriptions += 1;
            let topic = description_channel.as_ref().map_or("", |(t, _)| t.as_str());
            let urdf = match from_cdr::<crate::msgs::StringMsg>(data) {
                Ok(m) if m.data == current_urdf => return Ok(()),
                Ok(m) => m.data,
                Err(e) => {
                    description_refused.add("not a valid std_msgs/msg/String", || format!("on {topic}: {e}"));
                    return Ok(());
                }
            };
            // As the node: built beside the running robot, swapped in between two
            // JointStates, the old one's markers cleared; a bad one refused, the robot kept.
            let mut with = values.clone();
            with.push(("robot_description".into(), ParameterValue::String(urdf.clone())));
            match Offline::new(&with) {
                Ok((new, _)) => {
                    sink.log_time = log_time;
                    sink.publish_time = publish_time;
                    offline.clear_markers(&mut sink);
                    offline = new;
                    current_urdf = urdf;
                    first = true;
                    rebuilds += 1;
                }
                Err(e) => description_refused.add("refused", || {
                    format!("refused the URDF on {topic} (message {descriptions}): {e}; still serving {}", offline.describe())
                }),
            }
            return match sink.error.take() {
                Some(e) => Err(cannot_write(&e)),
                None => Ok(()),
            };
        }
        if imu_ids.contains(&id) {
            imus += 1;
            match from_cdr::<Imu>(data) {
                Ok(imu) => {
                    if let Err(e) = offline.imu(&imu) {
                        imu_dropped.add("refused", || e);
                    }
                }
                Err(e) => imu_dropped.add("not a valid sensor_msgs/msg/Imu", || e),
            }
            return Ok(());
        }
        if let Some(side) = wrench_ids.iter().position(|ids| ids.contains(&id)) {
            wrenches[side] += 1;
            let topic = &wrench_topics[side];
            match from_cdr::<InWrenchStamped>(data) {
                Ok(w) => {
                    if let Err(e) = offline.foot_wrench(side, &w) {
                        wrench_dropped.add(&format!("{:?}", e.reason), || format!("dropped a wrench on {topic}: {}", e.message));
                    }
                }
                Err(e) => wrench_dropped.add("not a valid geometry_msgs/msg/WrenchStamped", || format!("on {topic}: {e}")),
            }
            return Ok(());
        }
        received += 1;
        let js: JointState = match from_cdr(data) {
            Ok(js) => js,
            Err(e) => {
                dropped.add("not a valid sensor_msgs/msg/JointState", || format!("message {received}: {e}"));
                return Ok(());
            }
        };
        sink.log_time = log_time;
        sink.publish_time = publish_time;
        if first {
            offline.latched(js.header.stamp, &mut sink);
        }
        match offline.joint_state(&js, &mut sink) {
            Ok((sample, stamp_not_increasing)) => {
                first = false;
                processed += 1;
                not_increasing += u64::from(stamp_not_increasing);
                // the node's warnings, counted
                for (side, topic) in wrench_topics.iter().enumerate() {
                    if let Some(age) = sample.wrench_stale[side] {
                        wrench_warned.add("stale", || format!("message {received}: {}", stale_line(topic, age, max_age)));
                    }
                    if let Some(f) = sample.wrench_pulling[side] {
                        wrench_warned.add("pulling", || format!("message {received}: {}", pulling_line(topic, f)));
                    }
                }
                let polygon = offline.support_polygon();
                if next_snapshot < POLYGON_SNAPSHOTS && received > snapshot_at(next_snapshot) && !polygon.is_empty() {
                    // the same polygon again (a robot standing still) is drawn once
                    let same = polygons.last().is_some_and(|(_, p)| {
                        p.len() == polygon.len() && p.iter().zip(polygon).all(|(a, b)| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-6))
                    });
                    if !same {
                        polygons.push((sample.stamp, polygon.to_vec()));
                    }
                    while next_snapshot < POLYGON_SNAPSHOTS && received > snapshot_at(next_snapshot) {
                        next_snapshot += 1;
                    }
                }
                samples.push(sample);
            }
            Err(r) => dropped.add(&format!("{:?}", r.reason), || format!("message {received}: {}", r.message)),
        }
        match sink.error.take() {
            Some(e) => Err(cannot_write(&e)),
            None => Ok(()),
        }
    })?;
    if processed == 0 {
        let why = dropped.0.values().next().map_or("there are none".to_string(), |(_, m)| format!("the first: {m}"));
        return Err(format!(
            "{}: none of the {received} JointStates on '{js_topic}' could be used ({why}); no output written",
            input.display()
        ));
    }
    sink.writer.finish().map_err(|e| cannot_write(&e))?;
    let mut out = sink.writer.into_inner();
    out.flush().map_err(|e| cannot_write(&e))?;
    out.into_inner().map_err(|e| cannot_write(&e.error()))?.sync_all().map_err(|e| cannot_write(&e))?;

    let plot_pending = match &o.plot {
        None => None,
        Some(path) => {
            let p = Pending::new(path);
            let frame = samples_frame(&offline);
            let name = input.file_name().map_or_else(|| input.display().to_string(), |n| n.to_string_lossy().into_owned());
            let title = format!("{name}: {processed} JointStates on {js_topic}");
            let subtitle = format!("{}; positions in '{frame}'", offline.describe());
            std::fs::write(&p.tmp, run_plot(&samples, &polygons, offline.uses_wrenches(), &title, &subtitle, &frame))
                .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
            Some(p)
        }
    };
    pending.commit()?;
    if let Some(p) = plot_pending {
        p.commit()?;
    }
    let reasons = |d: &Dropped| -> serde_json::Value {
        d.0.iter().map(|(k, (n, first))| (k.clone(), json!({"count": n, "first": first}))).collect::<serde_json::Map<_, _>>().into()
    };
    Ok(json!({
        "input": input.display().to_string(),
        "output": o.output.display().to_string(),
        "plot": o.plot.as_ref().map(|p| p.display().to_string()),
        "robot": offline.describe(),
        "robot_from": robot_from,
        "joint_states": {"topic": js_topic, "messages": js_count,
                          "processed": processed, "dropped": dropped.total(), "reasons": reasons(&dropped),
                          "rates_not_differenced": not_increasing},
        "imu": {"topic": offline.uses_imu().then_some(imu_topic), "messages": imus, "refused": imu_dropped.total(), "reasons": reasons(&imu_dropped)},
        "robot_description": {"topic": description_channel.as_ref().map(|(t, _)| t.clone()), "messages": descriptions,
                              "rebuilds": rebuilds, "refused": description_refused.total(), "reasons": reasons(&description_refused)},
        "wrenches": {"topics": offline.uses_wrenches().then_some(wrench_topics), "messages": wrenches,
                     "refused": wrench_dropped.total(), "reasons": reasons(&wrench_dropped),
                     "warnings": reasons(&wrench_warned)},
        "warnings": warnings,
        "topics": sink.counts,
    }))
}

/// The frame the plotted values are in (the one `com` is stamped with).
fn samples_frame(offline: &Offline) -> String {
    offline.com_frame()
}

/// `biped bag ARGS...`: the JSON summary, or the one-line error.
pub fn main(args: &[String]) -> Result<String, String> {
    if args.iter().any(|a| a == "--help" || a == "-h") {
        return Ok(USAGE.to_string());
    }
    let o = Options::parse(args)?;
    run(&o).map(|v| serde_json::to_string_pretty(&v).expect("JSON values serialise"))
}
