//! The start-up lines: what runs, on which robot, and where its outputs go.

use super::engine::Core;
use super::input::some_names;
use super::publishers::Names;
use super::settings::NodeParams;
use biped_model::thesis::footprint::Heading;

/// The lines logged once the node is on the graph, in order: (info lines, warnings).
pub fn lines(fqn: &str, domain: u16, range: &str, core: &Core, params: &NodeParams, n: &Names) -> (Vec<String>, Vec<String>) {
    let s = core.settings();
    let r = &s.robot;
    let pendulum = match (&s.feet, &s.pendulum) {
        (Some(f), Ok(how)) => format!(
            "pendulum on feet '{}' and '{}' ({how}), stance {}",
            r.links[f.links[0]].name,
            r.links[f.links[1]].name,
            params.stance_side
        ),
        (_, Err(why)) => format!("pendulum and capture point off: {why}"),
        (None, Ok(_)) => "pendulum and capture point off".into(),
    };
    let published = if s.published.len() == r.links.len() {
        String::new()
    } else {
        format!(", {} in link_poses", s.published.len())
    };
    let mut lines = vec![format!(
        "started {fqn} on ROS domain {domain} (discovery {range}): robot '{}' from {}, {} joints, {} links (root '{}', {} fixed \
         joints{published}), total mass {} kg, gravity {} m/s^2; joints [{}]; {pendulum}",
        r.name,
        s.source,
        r.njoints(),
        r.links.len(),
        r.root_link(),
        r.fixed_joints.len(),
        r.total_mass,
        r.gravity,
        some_names(r.joint_names(), r.njoints()),
    )];
    // What the model kept but the user should know (an impossible inertia, a mimic tag
    // naming no joint): once, at startup.
    let mut warnings: Vec<String> = r.warnings.iter().map(|w| format!("robot '{}': {w}", r.name)).collect();
    if !r.mimic.is_identity() {
        let mimics: Vec<String> = r.mimic_joints().map(|(j, p, m, o)| format!("{j} = {m} * {p} + {o}")).collect();
        lines.push(format!("mimic joints (follow their joint unless a JointState names them): {}", mimics.join(", ")));
    }
    let pendulum_topics =
        if core.has_feet() { format!("{}, {}, {}, {}, ", n.pivot, n.coordinates, n.rates, n.capture_point) } else { String::new() };
    let markers = if s.publish_markers { format!("on {}", n.markers) } else { "off (publish_markers false)".into() };
    let description =
        if s.publish_robot_description { format!("on {}", n.robot_description) } else { "off (publish_robot_description false)".into() };
    let tf = if s.publish_tf { format!("on {} and {}", n.tf, n.tf_static) } else { "off (publish_tf false)".into() };
    lines.push(format!(
        "subscribes {}; publishes {}, {}, {}, {}, {pendulum_topics}markers {markers}, URDF {description}; TF {tf} (frames \
         '{}' + link names, root '{}'); services {}, {}",
        n.joint_states,
        n.link_poses,
        n.com,
        n.com_velocity,
        n.centroidal_momentum,
        params.frame_prefix,
        core.root_frame().as_str(),
        n.pendulum_forces,
        n.joint_torques,
    ));
    if let Some(f) = &s.feet {
        let torques = if s.publish_standing_torques {
            format!("; standing torques on {}", n.standing_torques)
        } else {
            String::new()
        };
        let source = if s.contacts.wrenches {
            "force (the measured foot wrenches; while they are stale, the model's: the centroidal momentum rate)"
        } else {
            "model (the centroidal momentum rate, joint accelerations from consecutive velocities)"
        };
        lines.push(format!(
            "balance: ZMP source {source} on {}; support polygon on {} and margins on {} from soles: {} ({}), {} ({}){torques}",
            n.zmp,
            n.support_polygon,
            n.balance_margins,
            r.links[f.links[0]].name,
            s.soles[0].describe(),
            r.links[f.links[1]].name,
            s.soles[1].describe(),
        ));
    }
    if let Some((imu, link)) = &s.imu {
        lines.push(format!(
            "use_imu: base orientation from sensor_msgs/Imu on {} (IMU fixed to '{}'); com, com_velocity, \
             centroidal_momentum, pivot, pendulum and capture point in the gravity-aligned frame '{}' (REP-120: z up, {}, origin between the feet on \
             the floor), published on TF as a child of the root; JointStates wait for the first Imu",
            n.imu,
            r.links[*link].name,
            imu.footprint_frame,
            match imu.heading {
                Heading::Base => "x along the base's heading",
                Heading::World => "x along the IMU world's east (footprint_heading world)",
            }
        ));
    }
    if core.has_feet() {
        let c = &s.contacts;
        lines.push(if c.wrenches {
            format!(
                "foot_wrenches: contacts on {} from the force/torque sensors on {} and {} (the ground's wrench on the foot{}; \
                 in contact above {:.3} N, out below {:.3} N; a wrench older than {} s before the JointState is stale), \
                 the CoP on {} and {}, the ZMP on {} from the measured wrenches (stale ones: the kinematics' contacts and the model's ZMP); pendulum pivot {}",
                n.contacts,
                n.foot_wrench[0],
                n.foot_wrench[1],
                if c.sign < 0.0 { ", the messages' sign flipped by foot_wrench_sign" } else { "" },
                c.force_on,
                c.force_off,
                c.max_age_ns as f64 * 1e-9,
                n.foot_cop[0],
                n.foot_cop[1],
                n.zmp,
                if c.pivot_from_cop { "at the stance foot's measured CoP" } else { "at the contact point (pivot_from_cop false)" }
            )
        } else {
            format!(
                "contacts on {} from the kinematics: the lower foot, and both within {} m of each other's height \
                 (foot_wrenches false: no CoP, no measured ZMP)",
                n.contacts, c.height_band
            )
        });
    }
    warnings.retain(|w| !w.is_empty());
    (lines, warnings)
}
