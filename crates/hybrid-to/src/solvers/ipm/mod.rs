//! Primal-dual interior-point method with a filter line search.
