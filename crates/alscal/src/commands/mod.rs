//! One module per subcommand.
pub mod demo;
pub mod georef;
pub mod measurements;
pub mod info;
