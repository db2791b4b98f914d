//! The `braidmesh` command line with the built-in densities; the parsing and every
//! command are in the library ([`braidmesh::cli::main_with`]).

fn main() {
    braidmesh::cli::main_with(braidmesh::Registry::new());
}
