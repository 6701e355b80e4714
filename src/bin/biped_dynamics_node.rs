//! `biped_dynamics_node`: see [`biped_dynamics::node`].

fn main() {
    std::process::exit(biped_dynamics::node::main(&biped_dynamics::app::argv()));
}
