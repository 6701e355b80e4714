//! How the robot stands: the feet's force/torque sensors (`foot_wrenches`), which feet are
//! in contact, each loaded foot's centre of pressure and the measured ZMP.
//!
//! A sensor's message (geometry_msgs/WrenchStamped, as ros2_control's
//! force_torque_sensor_broadcaster publishes it) is the wrench the ground exerts on the
//! foot, expressed in its `frame_id` (a link or fixed frame of the robot) about that frame's
//! origin; `foot_wrench_sign: -1.0` takes sensors that report the foot's wrench on the
//! ground instead. The latest valid sample of each foot is kept; a JointState uses it when
//! it is at most `foot_wrench_max_age` older than the JointState, else the contacts of that
//! JointState come from the kinematics.

use super::input::Refused;
use super::settings::Feet;
use crate::msgs::InWrenchStamped;
use biped_model::centre_of_pressure::{centre_of_pressure, zero_moment_point, Plane, PointWrench};
use biped_model::{Data, Robot};
use nalgebra::Vector3 as V3;

/// What the contact parameters select.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactSettings {
    /// Subscribe the feet's force/torque sensors.
    pub wrenches: bool,
    /// +1: the messages are the ground's wrench on the foot; −1: the foot's on the ground.
    pub sign: f64,
    /// A sample older than this before the JointState is stale (ns).
    pub max_age_ns: i64,
    /// The normal force above which a foot comes into contact, below which it leaves (N).
    pub force_on: f64,
    pub force_off: f64,
    /// Without sensors: the other foot is in contact too when its height is within this
    /// of the lower foot's (m).
    pub height_band: f64,
    /// With sensors: the pendulum's pivot is the stance foot's measured CoP.
    pub pivot_from_cop: bool,
}

impl ContactSettings {
    /// Checked parameters; the thresholds are fractions of the robot's weight `weight` (N).
    #[allow(clippy::too_many_arguments)]
    pub fn from_params(
        wrenches: bool,
        sign: f64,
        max_age: f64,
        load_on: f64,
        load_off: f64,
        height_band: f64,
        pivot_from_cop: bool,
        weight: f64,
    ) -> Result<ContactSettings, String> {
        if sign != 1.0 && sign != -1.0 {
            return Err(format!("parameter 'foot_wrench_sign' must be 1.0 or -1.0, got {sign}"));
        }
        if !(max_age > 0.0 && max_age <= 3600.0) {
            return Err(format!("parameter 'foot_wrench_max_age' must be a positive number of seconds (at most 3600), got {max_age}"));
        }
        if !(load_off >= 0.0 && load_on >= load_off && load_on.is_finite()) {
            return Err(format!(
                "parameters 'contact_load_on' ({load_on}) and 'contact_load_off' ({load_off}) must be fractions of the \
                 robot's weight with 0 <= contact_load_off <= contact_load_on (the hysteresis band)"
            ));
        }
        if !(height_band >= 0.0 && height_band.is_finite()) {
            return Err(format!("parameter 'contact_height_band' must be a finite number of metres >= 0, got {height_band}"));
        }
        Ok(ContactSettings {
            wrenches,
            sign,
            max_age_ns: (max_age * 1e9).round() as i64,
            force_on: load_on * weight,
            force_off: load_off * weight,
            height_band,
            pivot_from_cop,
        })
    }
}

/// Why a wrench was refused (one throttle slot per foot and reason).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WrenchReason {
    NonFinite = 0,
    UnknownFrame = 1,
    /// At a JointState: the latest sample is too old, or none has come.
    Stale = 2,
    /// At a JointState: the foot is pulled towards the ground (a sign convention reversed?).
    Pulling = 3,
}

pub const NUM_WRENCH_REASONS: usize = 4;

pub type WrenchRefused = Refused<WrenchReason>;

/// The latest valid sample of one foot, with the sign applied, in its sensor frame.
#[derive(Clone, Copy, Debug)]
struct Sample {
    stamp_ns: i64,
    link: usize,
    force: V3<f64>,
    torque: V3<f64>,
}

/// The sensors' latest samples and the contact state across JointStates.
#[derive(Clone, Debug)]
pub struct FeetState {
    pub settings: ContactSettings,
    latest: [Option<Sample>; 2],
    /// The last frame_id of each foot's messages and the link it names (None: unknown):
    /// a sensor repeats one frame, so each distinct name is looked up once.
    frames: [(String, Option<usize>); 2],
    /// The contact state of the latest accepted JointState (the hysteresis' memory).
    pub in_contact: [bool; 2],
    /// Whether that state came from the sensors.
    pub from_force: bool,
}

/// The contacts of one JointState, everything in the root frame.
#[derive(Clone, Copy, Debug)]
pub struct Stand {
    pub in_contact: [bool; 2],
    /// NaN from the kinematics.
    pub normal_force: [f64; 2],
    pub from_force: bool,
    /// Each loaded foot's wrench (root frame, about its sensor's origin).
    pub wrench: [Option<PointWrench>; 2],
    /// Each foot in contact: its CoP on its sole plane.
    pub cop: [Option<V3<f64>>; 2],
    /// With the sensors and a foot in contact: the ZMP on the floor.
    pub zmp: Option<V3<f64>>,
    /// Per foot: Some(age in seconds; infinite when none came) when its sample was too old.
    pub stale: [Option<f64>; 2],
    /// Per foot: the (negative) normal force when the ground pulls it.
    pub pulling: [Option<f64>; 2],
}

impl FeetState {
    pub fn new(settings: ContactSettings) -> FeetState {
        FeetState { settings, latest: [None; 2], frames: Default::default(), in_contact: [false; 2], from_force: false }
    }

    /// Takes one foot's message (0 left, 1 right), or says what is wrong with it (the
    /// previous sample stays).
    pub fn update(&mut self, side: usize, m: &InWrenchStamped, robot: &Robot, prefix: &str) -> Result<(), WrenchRefused> {
        let (f, t) = (&m.wrench.force, &m.wrench.torque);
        if ![f.x, f.y, f.z, t.x, t.y, t.z].iter().all(|v| v.is_finite()) {
            return Err(WrenchRefused {
                reason: WrenchReason::NonFinite,
                message: format!(
                    "the wrench must be finite, got force ({}, {}, {}) and torque ({}, {}, {})",
                    f.x, f.y, f.z, t.x, t.y, t.z
                ),
            });
        }
        let cache = &mut self.frames[side];
        if cache.0 != m.header.frame_id || (cache.0.is_empty() && cache.1.is_none()) {
            let name = m.header.frame_id.strip_prefix(prefix).unwrap_or(&m.header.frame_id);
            cache.1 = robot.link_index(name);
            cache.0.clear();
            cache.0.push_str(&m.header.frame_id);
        }
        let Some(link) = cache.1 else {
            return Err(WrenchRefused {
                reason: WrenchReason::UnknownFrame,
                message: format!(
                    "frame_id {} is no frame of the robot (its links: {})",
                    biped_model::error::quoted(&m.header.frame_id),
                    super::settings::link_list(robot)
                ),
            });
        };
        let s = self.settings.sign;
        self.latest[side] = Some(Sample {
            stamp_ns: m.header.stamp.to_nanos(),
            link,
            force: V3::new(f.x, f.y, f.z) * s,
            torque: V3::new(t.x, t.y, t.z) * s,
        });
        Ok(())
    }

    /// The contacts of a JointState at `stamp_ns` whose forward kinematics are in `data`:
    /// `contacts` are the feet's contact points (root frame), `up` the direction against
    /// gravity (root frame), `stance` the stance side when fixed by a parameter.
    pub fn stand(
        &self,
        data: &Data,
        feet: &Feet,
        contacts: &[V3<f64>; 2],
        up: &V3<f64>,
        stamp_ns: i64,
        stance: Option<usize>,
    ) -> Stand {
        let mut st = Stand {
            in_contact: [false; 2],
            normal_force: [f64::NAN; 2],
            from_force: false,
            wrench: [None; 2],
            cop: [None; 2],
            zmp: None,
            stale: [None; 2],
            pulling: [None; 2],
        };
        let heights = [up.dot(&contacts[0]), up.dot(&contacts[1])];
        let lower = usize::from(heights[0] >= heights[1]);
        if self.settings.wrenches {
            let mut fresh = true;
            for side in 0..2 {
                match self.latest[side] {
                    Some(s) if stamp_ns - s.stamp_ns <= self.settings.max_age_ns => {
                        let pose = &data.link_pose[s.link];
                        let w = PointWrench { point: pose.translation, force: pose.rotation * s.force, torque: pose.rotation * s.torque };
                        st.wrench[side] = Some(w);
                        st.normal_force[side] = w.force.dot(up);
                    }
                    Some(s) => {
                        st.stale[side] = Some((stamp_ns - s.stamp_ns) as f64 * 1e-9);
                        fresh = false;
                    }
                    None => {
                        st.stale[side] = Some(f64::INFINITY);
                        fresh = false;
                    }
                }
            }
            if fresh {
                st.from_force = true;
                for side in 0..2 {
                    let n = st.normal_force[side];
                    // Hysteresis, against the state of the latest sample measured.
                    let was = self.from_force && self.in_contact[side];
                    st.in_contact[side] = if was { n > self.settings.force_off } else { n > self.settings.force_on };
                    if n < -self.settings.force_on {
                        st.pulling[side] = Some(n);
                    }
                }
            } else {
                st.normal_force = [f64::NAN; 2];
                st.wrench = [None; 2];
            }
        }
        if !st.from_force {
            let first = stance.unwrap_or(lower);
            st.in_contact[first] = true;
            st.in_contact[1 - first] = (heights[0] - heights[1]).abs() <= self.settings.height_band;
        }
        // Each foot in contact: its CoP on its sole plane (through its contact point,
        // normal to the foot frame's z axis).
        for side in 0..2 {
            if let (true, Some(w)) = (st.in_contact[side], &st.wrench[side]) {
                let pose = &data.link_pose[feet.links[side]];
                let sole = Plane { point: contacts[side], normal: pose.rotation.column(2).into_owned() };
                st.cop[side] = centre_of_pressure(&sole, w);
            }
        }
        if st.from_force && (st.in_contact[0] || st.in_contact[1]) {
            let floor = Plane { point: contacts[lower], normal: *up };
            let ws = [st.wrench[0].unwrap_or_default(), st.wrench[1].unwrap_or_default()];
            st.zmp = zero_moment_point(&floor, &ws);
        }
        st
    }

    /// Remembers an accepted JointState's contacts: the next one's hysteresis starts from
    /// them when they were measured, from the on-threshold after the kinematics.
    pub fn commit(&mut self, st: &Stand) {
        self.in_contact = st.in_contact;
        self.from_force = st.from_force;
    }
}

impl Stand {
    /// The stance (pivot) foot: the parameter's, else the one in contact (the previous
    /// stance while both are), else the lower.
    pub fn stance(&self, fixed: Option<usize>, previous: Option<usize>, lower: usize) -> usize {
        if let Some(s) = fixed {
            return s;
        }
        match self.in_contact {
            [true, false] => 0,
            [false, true] => 1,
            [true, true] if self.from_force => match previous {
                Some(p) => p,
                None => usize::from(self.normal_force[1] > self.normal_force[0]),
            },
            _ => lower,
        }
    }
}
