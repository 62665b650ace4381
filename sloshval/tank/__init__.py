"""From a real tank to the paper's pendulum: geometry and the sloshing-mode finite elements."""
