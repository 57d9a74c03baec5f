//! The control law in the running loop, one test binary: hot swap of plugins, C laws and
//! damaged files ([`swap`], issue 6 and 22), and FMU laws ([`fmu`], issue 22).

#[path = "../common/mod.rs"]
mod common;

mod fmu;
mod swap;
