//! One module per subcommand.
pub mod demo;
pub mod georef;
pub mod sensitivity;
