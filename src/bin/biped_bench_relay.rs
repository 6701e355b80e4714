//! The cheapest ros2-client node of the node's shape: JointState in, PointStamped out
//! (x, y, z = the first three positions, the input's stamp and frame_id), nothing else.
//! It is the floor the benchmark (tests/bench/e2e.py, targets `relay` and `relay_hook`)
//! holds the node against, on the same machine in the same run, and what
//! tests/ros/test_event_loop_hook.py checks both RustDDS paths with.
//!
//!     biped_bench_relay [--hook] [--ns /NS]     subscribes NS/joint_states, publishes NS/com
//!
//! Default: the usual ros2-client way, an async stream on the main thread, so every
//! sample crosses from RustDDS's event-loop thread to the main thread and every write
//! back. `--hook`: the handler runs on the event-loop thread itself
//! (`DomainParticipant::set_user_traffic_hook`, vendor/rustdds/PATCHES.md), the main
//! thread only waits for SIGINT/SIGTERM. Run it inside tests/ros/netns.sh only.
use biped_dynamics::endpoints;
use biped_dynamics::msgs::{FrameId, JointState, OutHeader, Point, PointStamped};
use futures::StreamExt;
use ros2_client::{Context, NodeName, NodeOptions, Publisher, Subscription};

fn relayed(js: &JointState) -> PointStamped {
    let p = |i: usize| js.position.get(i).copied().unwrap_or(0.0);
    PointStamped {
        header: OutHeader { stamp: js.header.stamp, frame_id: FrameId::new(&js.header.frame_id) },
        point: Point { x: p(0), y: p(1), z: p(2) },
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let hook = args.iter().any(|a| a == "--hook");
    let ns = args.iter().position(|a| a == "--ns").and_then(|i| args.get(i + 1)).map_or("/", String::as_str);
    if let Err(e) = run(hook, ns) {
        biped_dynamics::logging::write_stderr(&format!("biped_bench_relay: {e}"));
        std::process::exit(1);
    }
}

fn run(hook: bool, ns: &str) -> Result<(), String> {
    let signals = async_signal::Signals::new([async_signal::Signal::Term, async_signal::Signal::Int])
        .map_err(|e| format!("signals: {e}"))?;
    let domain = biped_dynamics::environment::domain_id(std::env::var("ROS_DOMAIN_ID").ok().as_deref())?;
    let participant = ros2_client::dds::rustdds::DomainParticipantBuilder::new(domain)
        .build()
        .map_err(|e| format!("participant: {e}"))?;
    let context = Context::from_domain_participant(participant.clone()).map_err(|e| format!("context: {e}"))?;
    let mut node = context
        .new_node(NodeName::new(ns, "relay").map_err(|e| format!("{e}"))?, NodeOptions::new().enable_rosout(false))
        .map_err(|e| format!("node: {e}"))?;
    let prefix = if ns == "/" { String::new() } else { ns.trim_end_matches('/').to_string() };

    // The node's QoS (the same helpers): a best-effort reader; reliable outputs whose
    // full window drops instead of blocking (on the event-loop thread a block would wait
    // for ACKNACKs that thread handles).
    let sub: Subscription<JointState> =
        endpoints::best_effort_subscription(&mut node, &format!("{prefix}/joint_states"), "sensor_msgs", "JointState", 10)?;
    let publisher: Publisher<PointStamped> =
        endpoints::publisher(&mut node, &format!("{prefix}/com"), "geometry_msgs", "PointStamped", endpoints::reliable_volatile(10))?;

    let mut signals = signals.fuse();
    if hook {
        participant.set_user_traffic_hook(Some(Box::new(move || {
            while let Ok(Some((js, _))) = sub.take() {
                let _ = publisher.publish(relayed(&js));
            }
        })));
        smol::block_on(signals.next());
        // Before the participant goes: the hook owns the reader and the writer.
        participant.set_user_traffic_hook(None);
    } else {
        smol::block_on(async {
            let samples = sub.async_stream();
            futures::pin_mut!(samples);
            loop {
                futures::select! {
                    s = samples.select_next_some() => if let Ok((js, _)) = s {
                        let _ = publisher.publish(relayed(&js));
                    },
                    _ = signals.next() => break,
                }
            }
        });
    }
    drop(node);
    drop(context);
    Ok(())
}
