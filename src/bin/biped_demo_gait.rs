//! `biped_demo_gait`: see [`biped_dynamics::demo`].

fn main() {
    std::process::exit(biped_dynamics::demo::main(&biped_dynamics::app::argv()));
}
