//! The exported FMUs from outside, one test binary: through their C ABI in process
//! ([`c_abi`]), judged by FMPy ([`fmpy`]), and the slaves against `skyloop sim`
//! ([`slave_vs_sim`]). (The allocation test is a binary of its own: it installs a counting
//! global allocator.)

#[path = "../common/mod.rs"]
mod common;

mod c_abi;
mod fmpy;
mod slave_vs_sim;
