"""Pure physics of the paper's quadrotor: state, derivatives, rotors with saturation, mixer, RK4, ground."""
