//! Virtual Planetarium: a self-gravitating gas simulation shown on a planetarium dome.

pub mod export;
pub mod render;
pub mod sim;
