//! Line-search sequential quadratic programming with real-time iterations.
