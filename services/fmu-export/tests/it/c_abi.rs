//! The exported FMU driven through its C ABI in this process: the FMUs are built with
//! `export` from the built `libskyloop_fmu.so`, unpacked, and their binary opened with
//! `libloading`, as an importer opens it. With the importer's order — set the inputs,
//! read the outputs, doStep — and currents that change every tick (`skyloop sim`'s own
//! skyhook-nonlinear commands), every output at every communication point equals `skyloop
//! sim`'s sample bit for bit, for 1 ms and 5 ms steps, FMI 2.0 and 3.0. Also: every
//! function of FMPy's fmi2Functions.h / fmi3Functions.h resolves, a foreign token gives
//! NULL with the reason logged, a refused step is logged, and a law's state serialises
//! and restores bit for bit.
// Calling an FMU means calling C through raw function pointers: this test is an FMI
// importer, so it needs `unsafe` (each block says why it is sound).
#![allow(unsafe_code)]

use crate::common::*;
use libloading::Library;
use skyloop_fmu_export::layout::{LawVar, PlantVar, LAW, PLANT};
use skyloop_fmu_export::{ExportKind, FmiVersion};
use skyloop_model::sensors::NUM_CHANNELS;
use skyloop_model::{LawKind, LawParams, TickSample};
use skyloop_shared_types::VehicleState;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

const OK: c_int = 0;
const ERROR: c_int = 3;

/// An exported, unpacked FMU.
struct Unpacked {
    _scratch: Scratch,
    dir: PathBuf,
    token: String,
    model_identifier: String,
    fmi: FmiVersion,
}

fn unpacked(kind: ExportKind, fmi: FmiVersion) -> Unpacked {
    let scratch = Scratch::new("c-abi");
    let out = scratch.join("model.fmu");
    let report = export_default(kind, fmi, &out);
    let dir = scratch.join("unpacked");
    let mut zip = zip::ZipArchive::new(std::fs::File::open(&out).unwrap()).unwrap();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).unwrap();
        let path = dir.join(entry.enclosed_name().unwrap());
        if entry.is_dir() {
            std::fs::create_dir_all(&path).unwrap();
        } else {
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).unwrap();
            std::fs::write(&path, bytes).unwrap();
        }
    }
    Unpacked {
        _scratch: scratch,
        dir,
        token: report.token,
        model_identifier: report.model_identifier,
        fmi,
    }
}

impl Unpacked {
    fn library(&self) -> Library {
        let so = self
            .dir
            .join(self.fmi.binary_dir())
            .join(format!("{}.so", self.model_identifier));
        // SAFETY: the FMU's binary has no initialisers beyond Rust's std.
        unsafe { Library::new(so) }.unwrap()
    }
    fn resources(&self) -> PathBuf {
        self.dir.join("resources")
    }
}

/// Messages an FMI 3.0 instance logged (its instance environment).
type Log = Mutex<Vec<String>>;

extern "C" fn fmi3_logger(
    env: *mut c_void,
    _status: c_int,
    _cat: *const c_char,
    msg: *const c_char,
) {
    // SAFETY: the environment is the `Log` this test passed; the message a C string.
    let (log, msg) = unsafe { (&*(env as *const Log), CStr::from_ptr(msg)) };
    log.lock().unwrap().push(msg.to_string_lossy().into_owned());
}

/// `fmi2CallbackFunctions`, without a logger (a C-variadic logger cannot be written in
/// stable Rust; FMI 2.0 logging is checked through FMPy's in tests/it/fmpy.rs).
#[repr(C)]
struct Fmi2Callbacks {
    logger: *const c_void,
    allocate: *const c_void,
    free: *const c_void,
    step_finished: *const c_void,
    env: *mut c_void,
}

/// One FMU instance behind the calls both versions share.
trait Importer {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> c_int;
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> c_int;
    fn set_string(&mut self, vr: u32, value: &str) -> c_int;
    fn set_integer(&mut self, vr: u32, value: i32) -> c_int;
    fn initialize(&mut self, stop_s: f64) -> c_int;
    fn do_step(&mut self, t: f64, h: f64) -> c_int;
    fn get_state(&mut self) -> *mut c_void;
    fn set_state(&mut self, s: *mut c_void) -> c_int;
    fn free_state(&mut self, s: *mut c_void) -> c_int;
}

type Instance = *mut c_void;
type SetReal = unsafe extern "C" fn(Instance, *const u32, usize, *const f64) -> c_int;
type GetReal = unsafe extern "C" fn(Instance, *const u32, usize, *mut f64) -> c_int;
type NoArgs = unsafe extern "C" fn(Instance) -> c_int;
type StatePtr = unsafe extern "C" fn(Instance, *mut *mut c_void) -> c_int;
type State = unsafe extern "C" fn(Instance, *mut c_void) -> c_int;

/// Looks `name` up in `lib` as a `T`.
///
/// # Safety
/// `T` must be the function's C type.
unsafe fn sym<T: Copy>(lib: &Library, name: &str) -> T {
    // SAFETY: the caller names the type; the symbol is an exported function.
    *unsafe { lib.get::<T>(name.as_bytes()) }.unwrap_or_else(|e| panic!("{name}: {e}"))
}

struct Fmi2 {
    _lib: Library,
    c: Instance,
    set_real: SetReal,
    get_real: GetReal,
    do_step: unsafe extern "C" fn(Instance, f64, f64, c_int) -> c_int,
    get_state: StatePtr,
    set_state: State,
    free_state: StatePtr,
    lib_fns: (NoArgs, NoArgs, unsafe extern "C" fn(Instance)),
}

impl Fmi2 {
    fn new(fmu: &Unpacked, guid: &str) -> Option<Self> {
        let lib = fmu.library();
        type Instantiate = unsafe extern "C" fn(
            *const c_char,
            c_int,
            *const c_char,
            *const c_char,
            *const Fmi2Callbacks,
            c_int,
            c_int,
        ) -> Instance;
        let callbacks = Fmi2Callbacks {
            logger: std::ptr::null(),
            allocate: std::ptr::null(),
            free: std::ptr::null(),
            step_finished: std::ptr::null(),
            env: std::ptr::null_mut(),
        };
        let name = CString::new("plant").unwrap();
        let guid = CString::new(guid).unwrap();
        // A `file://` URI with a percent-escape, as tools write them.
        let uri = format!("file://{}", fmu.resources().display()).replace('-', "%2D");
        let uri = CString::new(uri).unwrap();
        // SAFETY: the signatures are fmi2FunctionTypes.h's; the strings and the callbacks
        // outlive the call (FMI 2.0 lets the FMU keep only what it copies).
        unsafe {
            let instantiate: Instantiate = sym(&lib, "fmi2Instantiate");
            let c = instantiate(
                name.as_ptr(),
                1,
                guid.as_ptr(),
                uri.as_ptr(),
                &callbacks,
                0,
                0,
            );
            if c.is_null() {
                return None;
            }
            Some(Self {
                c,
                set_real: sym(&lib, "fmi2SetReal"),
                get_real: sym(&lib, "fmi2GetReal"),
                do_step: sym(&lib, "fmi2DoStep"),
                get_state: sym(&lib, "fmi2GetFMUstate"),
                set_state: sym(&lib, "fmi2SetFMUstate"),
                free_state: sym(&lib, "fmi2FreeFMUstate"),
                lib_fns: (
                    sym(&lib, "fmi2EnterInitializationMode"),
                    sym(&lib, "fmi2ExitInitializationMode"),
                    sym(&lib, "fmi2FreeInstance"),
                ),
                _lib: lib,
            })
        }
    }
}

// SAFETY (for every call below): `self.c` is a live instance of the library the
// function pointers come from, and the slices hold as many elements as passed.
impl Importer for Fmi2 {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> c_int {
        unsafe { (self.set_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> c_int {
        unsafe { (self.get_real)(self.c, vrs.as_ptr(), vrs.len(), values.as_mut_ptr()) }
    }
    fn set_string(&mut self, vr: u32, value: &str) -> c_int {
        let v = CString::new(value).unwrap();
        let p = [v.as_ptr()];
        unsafe {
            let f: unsafe extern "C" fn(
                Instance,
                *const u32,
                usize,
                *const *const c_char,
            ) -> c_int = sym(&self._lib, "fmi2SetString");
            f(self.c, &vr, 1, p.as_ptr())
        }
    }
    fn set_integer(&mut self, vr: u32, value: i32) -> c_int {
        unsafe {
            let f: unsafe extern "C" fn(Instance, *const u32, usize, *const c_int) -> c_int =
                sym(&self._lib, "fmi2SetInteger");
            f(self.c, &vr, 1, &value)
        }
    }
    fn initialize(&mut self, stop_s: f64) -> c_int {
        unsafe {
            let setup: unsafe extern "C" fn(Instance, c_int, f64, f64, c_int, f64) -> c_int =
                sym(&self._lib, "fmi2SetupExperiment");
            let s = setup(self.c, 0, 0.0, 0.0, 1, stop_s);
            if s != OK {
                return s;
            }
            let s = (self.lib_fns.0)(self.c);
            if s != OK {
                return s;
            }
            (self.lib_fns.1)(self.c)
        }
    }
    fn do_step(&mut self, t: f64, h: f64) -> c_int {
        unsafe { (self.do_step)(self.c, t, h, 1) }
    }
    fn get_state(&mut self) -> *mut c_void {
        let mut s = std::ptr::null_mut();
        assert_eq!(unsafe { (self.get_state)(self.c, &mut s) }, OK);
        s
    }
    fn set_state(&mut self, s: *mut c_void) -> c_int {
        unsafe { (self.set_state)(self.c, s) }
    }
    fn free_state(&mut self, s: *mut c_void) -> c_int {
        let mut s = s;
        unsafe { (self.free_state)(self.c, &mut s) }
    }
}

impl Drop for Fmi2 {
    fn drop(&mut self) {
        // SAFETY: frees the live instance once.
        unsafe { (self.lib_fns.2)(self.c) }
    }
}

struct Fmi3 {
    lib: Library,
    c: Instance,
    log: Box<Log>,
}

type Fmi3Get = unsafe extern "C" fn(Instance, *const u32, usize, *mut f64, usize) -> c_int;
type Fmi3Set = unsafe extern "C" fn(Instance, *const u32, usize, *const f64, usize) -> c_int;

impl Fmi3 {
    fn new(fmu: &Unpacked, token: &str) -> Result<Self, Vec<String>> {
        let lib = fmu.library();
        type Instantiate = unsafe extern "C" fn(
            *const c_char,
            *const c_char,
            *const c_char,
            bool,
            bool,
            bool,
            bool,
            *const u32,
            usize,
            *mut c_void,
            Option<extern "C" fn(*mut c_void, c_int, *const c_char, *const c_char)>,
            *const c_void,
        ) -> Instance;
        let log: Box<Log> = Box::default();
        let name = CString::new("plant3").unwrap();
        let token = CString::new(token).unwrap();
        let path = CString::new(format!("{}/", fmu.resources().display())).unwrap();
        // SAFETY: the signature is fmi3FunctionTypes.h's; `log` outlives the instance
        // (it is dropped with it).
        let c = unsafe {
            let instantiate: Instantiate = sym(&lib, "fmi3InstantiateCoSimulation");
            instantiate(
                name.as_ptr(),
                token.as_ptr(),
                path.as_ptr(),
                false,
                true,
                false,
                false,
                std::ptr::null(),
                0,
                &*log as *const Log as *mut c_void,
                Some(fmi3_logger),
                std::ptr::null(),
            )
        };
        if c.is_null() {
            return Err(log.lock().unwrap().clone());
        }
        Ok(Self { lib, c, log })
    }

    fn messages(&self) -> Vec<String> {
        self.log.lock().unwrap().clone()
    }

    /// # Safety
    /// `T` must be the function's C type.
    unsafe fn f<T: Copy>(&self, name: &str) -> T {
        // SAFETY: the caller's contract.
        unsafe { sym(&self.lib, name) }
    }
}

impl Importer for Fmi3 {
    fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> c_int {
        unsafe {
            let f: Fmi3Set = self.f("fmi3SetFloat64");
            f(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_ptr(),
                values.len(),
            )
        }
    }
    fn get_real(&mut self, vrs: &[u32], values: &mut [f64]) -> c_int {
        unsafe {
            let f: Fmi3Get = self.f("fmi3GetFloat64");
            f(
                self.c,
                vrs.as_ptr(),
                vrs.len(),
                values.as_mut_ptr(),
                values.len(),
            )
        }
    }
    fn set_string(&mut self, vr: u32, value: &str) -> c_int {
        let v = CString::new(value).unwrap();
        let p = [v.as_ptr()];
        unsafe {
            let f: unsafe extern "C" fn(
                Instance,
                *const u32,
                usize,
                *const *const c_char,
                usize,
            ) -> c_int = self.f("fmi3SetString");
            f(self.c, &vr, 1, p.as_ptr(), 1)
        }
    }
    fn set_integer(&mut self, vr: u32, value: i32) -> c_int {
        unsafe {
            let f: unsafe extern "C" fn(Instance, *const u32, usize, *const i32, usize) -> c_int =
                self.f("fmi3SetInt32");
            f(self.c, &vr, 1, &value, 1)
        }
    }
    fn initialize(&mut self, stop_s: f64) -> c_int {
        unsafe {
            let enter: unsafe extern "C" fn(Instance, bool, f64, f64, bool, f64) -> c_int =
                self.f("fmi3EnterInitializationMode");
            let s = enter(self.c, false, 0.0, 0.0, true, stop_s);
            if s != OK {
                return s;
            }
            let exit: NoArgs = self.f("fmi3ExitInitializationMode");
            exit(self.c)
        }
    }
    fn do_step(&mut self, t: f64, h: f64) -> c_int {
        let (mut event, mut terminate, mut early, mut last) = (true, true, true, -1.0);
        let s = unsafe {
            let f: unsafe extern "C" fn(
                Instance,
                f64,
                f64,
                bool,
                *mut bool,
                *mut bool,
                *mut bool,
                *mut f64,
            ) -> c_int = self.f("fmi3DoStep");
            f(
                self.c,
                t,
                h,
                true,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last,
            )
        };
        assert!(!event && !terminate && !early);
        if s == OK {
            // The FMU's time is k·T, not the importer's t + h.
            assert!((last - (t + h)).abs() < 1e-12, "lastSuccessfulTime {last}");
        }
        s
    }
    fn get_state(&mut self) -> *mut c_void {
        let mut s = std::ptr::null_mut();
        let f: StatePtr = unsafe { self.f("fmi3GetFMUState") };
        assert_eq!(unsafe { f(self.c, &mut s) }, OK);
        s
    }
    fn set_state(&mut self, s: *mut c_void) -> c_int {
        let f: State = unsafe { self.f("fmi3SetFMUState") };
        unsafe { f(self.c, s) }
    }
    fn free_state(&mut self, s: *mut c_void) -> c_int {
        let mut s = s;
        let f: StatePtr = unsafe { self.f("fmi3FreeFMUState") };
        unsafe { f(self.c, &mut s) }
    }
}

impl Drop for Fmi3 {
    fn drop(&mut self) {
        // SAFETY: frees the live instance once; `log` is dropped after it.
        unsafe {
            let free: unsafe extern "C" fn(Instance) = self.f("fmi3FreeInstance");
            free(self.c)
        }
    }
}

/// Drives an initialised plant over `samples` in steps of `every` ticks, checking every
/// output at every communication point; returns the number of values compared.
fn drive(
    fmu: &mut dyn Importer,
    samples: &[TickSample],
    sensors: &[[f64; NUM_CHANNELS]],
    every: usize,
) -> usize {
    let vrs = output_vrs();
    let mut got = vec![0.0; vrs.len()];
    let mut compared = 0;
    for k in (0..samples.len()).step_by(every) {
        assert_eq!(
            fmu.set_real(&current_vrs(), &samples[k].applied_current_a),
            OK
        );
        assert_eq!(fmu.get_real(&vrs, &mut got), OK);
        let diffs = differences(k, &got, &expected_outputs(&samples[k], &sensors[k]));
        assert!(diffs.is_empty(), "{}", diffs.join("\n"));
        compared += got.len();
        let n = every.min(samples.len() - k);
        assert_eq!(
            fmu.do_step(k as f64 * 1e-3, n as f64 * 1e-3),
            OK,
            "step at {k}"
        );
    }
    compared
}

fn plant(fmu: &Unpacked) -> Box<dyn Importer> {
    match fmu.fmi {
        FmiVersion::V2 => Box::new(Fmi2::new(fmu, &fmu.token).expect("instantiated")),
        FmiVersion::V3 => Box::new(Fmi3::new(fmu, &fmu.token).expect("instantiated")),
    }
}

#[test]
fn the_c_abi_gives_sims_bits_for_1_ms_and_5_ms_steps_in_both_versions() {
    let model = model();
    let bump = scenario("bump", None, None, None);
    let (every_tick, every_tick_sensors) = sim_run_of(&model, &bump, LawKind::SkyhookNonlinear);
    let (held, held_sensors) = sim_run(
        &model,
        &bump,
        &mut Held::new(&model, LawKind::SkyhookNonlinear, 5),
    );
    let mut report = Vec::new();
    for fmi in [FmiVersion::V2, FmiVersion::V3] {
        let fmu = unpacked(ExportKind::Plant, fmi);
        let mut one = plant(&fmu);
        assert_eq!(one.initialize(5.0), OK);
        let n1 = drive(one.as_mut(), &every_tick, &every_tick_sensors, 1);
        let mut five = plant(&fmu);
        assert_eq!(five.initialize(5.0), OK);
        let n5 = drive(five.as_mut(), &held, &held_sensors, 5);
        report.push(format!(
            "{fmi}: {n1} values at 1 ms, {n5} at 5 ms, all bit-equal"
        ));
    }
    println!("{}", report.join("\n"));
}

#[test]
fn parameters_set_through_the_c_abi_choose_the_road() {
    let model = model();
    let road = scenario("iso8608", Some(8.0), Some(7), Some(1.0));
    let (samples, sensors) = sim_run_of(&model, &road, LawKind::Passive);
    for fmi in [FmiVersion::V2, FmiVersion::V3] {
        let fmu = unpacked(ExportKind::Plant, fmi);
        let mut p = plant(&fmu);
        assert_eq!(
            p.set_string(PLANT.value_reference(PlantVar::Scenario, 0), "iso8608"),
            OK
        );
        assert_eq!(
            p.set_real(&[PLANT.value_reference(PlantVar::Speed, 0)], &[8.0]),
            OK
        );
        assert_eq!(
            p.set_integer(PLANT.value_reference(PlantVar::Seed, 0), 7),
            OK
        );
        assert_eq!(p.initialize(1.0), OK);
        drive(p.as_mut(), &samples, &sensors, 1);
    }
}

#[test]
fn a_saved_state_restores_through_the_c_abi() {
    for fmi in [FmiVersion::V2, FmiVersion::V3] {
        let fmu = unpacked(ExportKind::Plant, fmi);
        let mut p = plant(&fmu);
        assert_eq!(p.initialize(5.0), OK);
        for k in 0..550 {
            assert_eq!(p.do_step(k as f64 * 1e-3, 1e-3), OK);
        }
        let saved = p.get_state();
        let vrs = output_vrs();
        let run = |p: &mut dyn Importer| -> Vec<f64> {
            let mut all = Vec::new();
            let mut v = vec![0.0; vrs.len()];
            for k in 550..650 {
                assert_eq!(p.set_real(&current_vrs(), &[(k % 5) as f64 * 0.4; 4]), OK);
                assert_eq!(p.get_real(&vrs, &mut v), OK);
                all.extend_from_slice(&v);
                assert_eq!(p.do_step(k as f64 * 1e-3, 1e-3), OK);
            }
            all
        };
        let first = run(p.as_mut());
        assert_eq!(p.set_state(saved), OK);
        assert_eq!(run(p.as_mut()), first, "{fmi}");
        assert_eq!(p.free_state(saved), OK);
    }
}

#[test]
fn a_foreign_token_gives_null_with_the_reason_logged() {
    let fmu = unpacked(ExportKind::Plant, FmiVersion::V3);
    let messages = Fmi3::new(&fmu, "{not-this-fmu}").err().expect("refused");
    assert!(
        messages
            .iter()
            .any(|m| m.contains("instantiationToken `{not-this-fmu}` does not match")),
        "{messages:?}"
    );
    let fmu2 = unpacked(ExportKind::Plant, FmiVersion::V2);
    assert!(Fmi2::new(&fmu2, "{not-this-fmu}").is_none());
    // The FMI 2.0 archive's resources refuse the FMI 3.0 entry point.
    let messages = Fmi3::new(&fmu2, &fmu2.token).err().expect("refused");
    assert!(
        messages
            .iter()
            .any(|m| m
                .contains("this is an FMI 2.0 FMU, instantiated through the FMI 3.0 functions")),
        "{messages:?}"
    );
}

#[test]
fn a_refused_step_is_logged_and_leaves_the_fmu_usable() {
    let fmu = unpacked(ExportKind::Plant, FmiVersion::V3);
    let mut p = Fmi3::new(&fmu, &fmu.token).unwrap();
    assert_eq!(p.initialize(5.0), OK);
    assert_eq!(p.do_step(0.0, 1.5e-3), ERROR);
    assert_eq!(p.do_step(0.001, 1e-3), ERROR);
    let m = p.messages();
    assert!(
        m.iter().any(|m| m.contains(
            "fmi3DoStep: communication step 0.0015 s is not a positive whole number of ticks"
        )),
        "{m:?}"
    );
    assert!(
        m.iter()
            .any(|m| m
                .contains("currentCommunicationPoint 0.001 s is not the FMU's present time 0 s")),
        "{m:?}"
    );
    assert_eq!(p.do_step(0.0, 2e-3), OK);
}

#[test]
fn a_law_fmu_steps_the_native_law_and_serialises_its_state_bit_for_bit() {
    let fmu = unpacked(ExportKind::Law(LawKind::SkyhookNonlinear), FmiVersion::V3);
    let mut law = Fmi3::new(&fmu, &fmu.token).unwrap();
    assert_eq!(law.initialize(5.0), OK);
    let model = model();
    let mut native = LawKind::SkyhookNonlinear.instantiate(&LawParams::from_model(&model));
    let inputs: Vec<u32> = (1..=35).collect();
    let outputs: Vec<u32> = (0..4)
        .map(|d| LAW.value_reference(LawVar::Current, d))
        .collect();
    let bump = scenario("bump", None, None, None);
    let (samples, _) = sim_run_of(&model, &bump, LawKind::Passive);
    let mut got = [0.0; 4];
    let mut saved = std::ptr::null_mut();
    let mut after_save = Vec::new();
    for (k, s) in samples.iter().enumerate().take(1500) {
        let mut values: Vec<f64> = s.state.position.to_vec();
        values.extend_from_slice(&s.state.velocity);
        values.push(s.time_s);
        assert_eq!(law.set_real(&inputs, &values), OK);
        assert_eq!(law.do_step(k as f64 * 1e-3, 1e-3), OK);
        assert_eq!(law.get_real(&outputs, &mut got), OK);
        let state = VehicleState {
            position: s.state.position,
            velocity: s.state.velocity,
        };
        assert_eq!(got, native.step(&state).current_a, "tick {k}");
        if k == 999 {
            saved = law.get_state();
        }
        if k > 999 {
            after_save.push(got);
        }
    }
    // Serialise, deserialise into a new handle, restore, and replay: the same bits.
    type Size = unsafe extern "C" fn(Instance, *mut c_void, *mut usize) -> c_int;
    type Ser = unsafe extern "C" fn(Instance, *mut c_void, *mut u8, usize) -> c_int;
    type De = unsafe extern "C" fn(Instance, *const u8, usize, *mut *mut c_void) -> c_int;
    // SAFETY: fmi3FunctionTypes.h's signatures, a live instance and state, a buffer of
    // the size asked for.
    let restored = unsafe {
        let (size, ser, de): (Size, Ser, De) = (
            law.f("fmi3SerializedFMUStateSize"),
            law.f("fmi3SerializeFMUState"),
            law.f("fmi3DeserializeFMUState"),
        );
        let mut n = 0usize;
        assert_eq!(size(law.c, saved, &mut n), OK);
        let mut bytes = vec![0u8; n];
        assert_eq!(ser(law.c, saved, bytes.as_mut_ptr(), n), OK);
        let mut restored = std::ptr::null_mut();
        assert_eq!(de(law.c, bytes.as_ptr(), n, &mut restored), OK);
        restored
    };
    assert_eq!(law.set_state(restored), OK);
    for (i, s) in samples.iter().enumerate().skip(1000).take(500) {
        let mut values: Vec<f64> = s.state.position.to_vec();
        values.extend_from_slice(&s.state.velocity);
        values.push(s.time_s);
        assert_eq!(law.set_real(&inputs, &values), OK);
        assert_eq!(law.do_step(i as f64 * 1e-3, 1e-3), OK);
        assert_eq!(law.get_real(&outputs, &mut got), OK);
        assert_eq!(got, after_save[i - 1000], "replayed tick {i}");
    }
    assert_eq!(law.free_state(saved), OK);
    assert_eq!(law.free_state(restored), OK);
}

/// The function names of an FMI header: every `#define fmiXName fmiXFullName(fmiXName)`.
fn header_functions(path: &Path, prefix: &str) -> Vec<String> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .filter_map(|l| {
            let mut w = l.split_whitespace();
            match (w.next(), w.next(), w.next()) {
                (Some("#define"), Some(name), Some(full))
                    if name.starts_with(prefix) && full.contains("FullName(") =>
                {
                    Some(name.to_string())
                }
                _ => None,
            }
        })
        .collect()
}

#[test]
fn every_function_of_both_headers_is_exported() {
    let headers = match skyloop_test_support::fmpy::fmi_headers() {
        Ok(dir) => dir,
        Err(why) => {
            println!("FMPy is absent, so are its FMI headers ({why}): not checked");
            return;
        }
    };
    let lib_path = built_binary();
    // SAFETY: the FMU binary has no initialisers beyond Rust's std.
    let lib = unsafe { Library::new(&lib_path) }.unwrap();
    for (header, prefix, expected) in [
        ("fmi2Functions.h", "fmi2", 44),
        ("fmi3Functions.h", "fmi3", 75),
    ] {
        let names = header_functions(&headers.join(header), prefix);
        assert_eq!(names.len(), expected, "{header}: {names:?}");
        for name in names {
            // SAFETY: only the address is looked up, never called.
            let found = unsafe { lib.get::<*const c_void>(name.as_bytes()) };
            assert!(
                found.is_ok(),
                "{name} is not exported by {}",
                lib_path.display()
            );
        }
    }
}
