//! The built-in Whitted ray tracer.
