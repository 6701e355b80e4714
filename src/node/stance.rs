//! What the stance parameters select, checked at start-up: how contacts are decided
//! (the feet's sensors, thresholds, the height band) and each foot's sole. Nothing here
//! knows the node's other settings, so that the settings can hold these.

use biped_model::{LinkIndex, Robot, Transform};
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

/// A foot's sole in its link's frame: a rectangle (its four corners), or a point foot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SoleShape {
    Point(V3<f64>),
    Rectangle([V3<f64>; 4]),
}

impl Default for SoleShape {
    fn default() -> Self {
        SoleShape::Point(V3::zeros())
    }
}

impl SoleShape {
    pub(super) fn corners(&self) -> &[V3<f64>] {
        match self {
            SoleShape::Point(p) => std::slice::from_ref(p),
            SoleShape::Rectangle(c) => c,
        }
    }

    /// For the start-up line.
    pub fn describe(&self) -> String {
        match self {
            SoleShape::Point(p) => format!("a point at {:?}", p.as_slice()),
            SoleShape::Rectangle(c) => {
                let (l, w) = ((c[0] - c[1]).norm(), (c[1] - c[2]).norm());
                format!("{l} x {w} m centred at {:?}", ((c[0] + c[2]) * 0.5).as_slice())
            }
        }
    }
}

fn rectangle(origin: &Transform, half_x: f64, half_y: f64, z: f64) -> [V3<f64>; 4] {
    [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)].map(|(sx, sy)| origin.act(&V3::new(sx * half_x, sy * half_y, z)))
}

/// Each foot's sole: from `sole_length`/`sole_width` (centred on `sole_offset`, else on
/// the contact point, in the foot frame's x–y plane), else the bottom face (−z) of the
/// foot link's first collision box in the URDF, else the contact point.
/// `feet`: each foot's link and contact point (in the link frame).
pub fn soles(
    (sole_length, sole_width, sole_offset): (f64, f64, &[f64]),
    urdf: &str,
    robot: &Robot,
    feet: [(LinkIndex, V3<f64>); 2],
) -> Result<[SoleShape; 2], String> {
    if sole_length > 0.0 {
        return Ok([0, 1].map(|s| {
            let centre = if sole_offset.len() == 3 { V3::new(sole_offset[0], sole_offset[1], sole_offset[2]) } else { feet[s].1 };
            let at = Transform { rotation: nalgebra::Matrix3::identity(), translation: centre };
            SoleShape::Rectangle(rectangle(&at, 0.5 * sole_length, 0.5 * sole_width, 0.0))
        }));
    }
    if !sole_offset.is_empty() {
        return Err("parameter 'sole_offset': give sole_length and sole_width too (the sole is a rectangle around it)".into());
    }
    // The URDF has been read once already: a failure here is no new news, only no boxes.
    let doc = urdf_rs::read_from_string(urdf).ok();
    Ok([0, 1].map(|s| {
        let name = &robot.links[feet[s].0].name;
        let boxed = doc.as_ref().and_then(|d| d.links.iter().find(|l| l.name == *name)).and_then(|l| {
            l.collision.iter().find_map(|c| match &c.geometry {
                urdf_rs::Geometry::Box { size } if size.0.iter().all(|x| x.is_finite() && *x > 0.0) => {
                    Some((Transform::from_xyz_rpy(c.origin.xyz.0, c.origin.rpy.0), size.0))
                }
                _ => None,
            })
        });
        match boxed {
            Some((origin, size)) => SoleShape::Rectangle(rectangle(&origin, 0.5 * size[0], 0.5 * size[1], -0.5 * size[2])),
            None => SoleShape::Point(feet[s].1),
        }
    }))
}

