//! The cross-check against POV-Ray: export a scene, render it with POV-Ray
//! under settings comparable with the built-in tracer (same resolution, AA
//! off unless asked, linear output), and measure how far the images differ.

pub mod metrics;
pub mod povray;

pub use metrics::{Metrics, RgbImage, compare, difference_image, side_by_side};
