//! Rapier colliders built from a map, and collision queries.
