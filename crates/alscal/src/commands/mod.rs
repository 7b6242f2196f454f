//! One module per subcommand.
pub mod calibrate;
pub mod demo;
pub mod georef;
pub mod info;
pub mod measurements;
pub mod sensitivity;
pub mod simulate;
pub mod tpu;
