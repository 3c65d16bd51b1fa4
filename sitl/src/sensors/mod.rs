//! Depth camera and planar lidar by ray casting, and their noise model.
