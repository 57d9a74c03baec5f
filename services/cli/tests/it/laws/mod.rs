//! The control law in the running loop: hot swap of plugins, C laws and damaged files
//! ([`swap`], issue 6 and 22), and FMU laws ([`fmu`], issue 22).

mod fmu;
mod swap;
