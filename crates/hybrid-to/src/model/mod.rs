//! The term-based problem model: variables in named blocks, costs and
//! constraints written once over a generic scalar, with exact derivatives.
