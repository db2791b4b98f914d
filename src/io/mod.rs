//! Input and output: scene files ([`scene`]), one-line parse errors ([`input_errors`]) and
//! result folders ([`output`]).

pub mod input_errors;
pub mod output;
pub mod scene;
