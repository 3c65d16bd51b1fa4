//! Top-down map pictures: obstacles by kind, the spawn point, trajectories from CSV.
