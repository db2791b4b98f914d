//! Input and output: scene files ([`scene`]), one-line parse errors ([`input_errors`]) and
//! result folders ([`output`], written as a unit under a lock by [`run_folder`]).

pub mod input_errors;
pub mod output;
pub mod run_folder;
pub mod scene;
