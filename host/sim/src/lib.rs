//! Native rapier3d tabletop simulator: letters, bowls, suction gripper, RGB-D rendering, the two tasks.
