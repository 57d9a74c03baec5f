//! What skyloop's tests share and no shipped code needs. It depends on nothing, so a
//! crate low in the graph (the model, the law ABI) can dev-depend on it without pulling
//! in the runtime and iceoryx2.

pub mod alloc_count;
pub mod fmpy;
pub mod fmu_fixture;
pub mod installer;
pub mod json_schema_judge;
