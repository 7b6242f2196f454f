//! One module per subcommand.
pub mod calibrate;
pub mod demo;
pub mod georef;
pub mod sensitivity;
pub mod simulate;
