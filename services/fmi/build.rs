//! Compiles the FMI 2.0 logger shim (`src/ffi/fmi2_logger.c`): FMI 2.0's logger callback
//! is a variadic C function, which stable Rust cannot define.

fn main() {
    println!("cargo:rerun-if-changed=src/ffi/fmi2_logger.c");
    cc::Build::new()
        .file("src/ffi/fmi2_logger.c")
        .flag_if_supported("-std=c11")
        .warnings(true)
        .extra_warnings(true)
        .warnings_into_errors(true)
        .compile("skyloop_fmi2_logger");
}
