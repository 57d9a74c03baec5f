//! Law FMUs built by hand for the tests: `fixtures/fmu/c_law.c` (a co-simulation FMU in C
//! against the official FMI headers FMPy ships) compiled by the system C compiler, a
//! `modelDescription.xml` written here for FMI 2.0 or 3.0, and the archive zipped by the
//! FMPy environment's Python `zipfile` — tools that share no code with skyloop's importer.
//! A [`Variant`] makes each malformed FMU the importer must refuse (model exchange only,
//! only `binaries/win64`, a missing or mistyped output, damaged XML, …); the `hostile_*`
//! helpers rewrite a good archive into a hostile one (a zip bomb, `../escape`, an absolute
//! name, a symlink entry, a size that lies, an oversized modelDescription, a cut file).
//!
//! Every builder returns `Err("SKIPPED: …")` when the C compiler or FMPy cannot be had;
//! the caller prints it and returns, so that a machine without them says it skipped
//! rather than passing silently. This crate stays free of dependencies: no zip crate here.
//!
//! ```no_run
//! use skyloop_test_support::fmu_fixture::{build_c_law_fmu, FmiVersion, Variant};
//! let dir = std::env::temp_dir();
//! let fmu = match build_c_law_fmu(&dir, FmiVersion::Fmi3, &Variant::default()) {
//!     Ok(path) => path,
//!     Err(skip) => return eprintln!("{skip}"),
//! };
//! # let _ = fmu;
//! ```

use crate::fmpy;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

/// The fixture's `modelIdentifier` (and so its binary's file name, `c_law.so`).
pub const MODEL_IDENTIFIER: &str = "c_law";
/// The fixture's GUID (FMI 2.0) / instantiationToken (FMI 3.0), compiled into the binary.
pub const TOKEN: &str = "{5a1b0c1e-0000-4c1a-9e00-00000000c1aw}";
/// Value reference of the first output; outputs are 10..=13 in damper order.
pub const OUTPUT_VR0: u32 = 10;
/// The soft-start ramp the default fixture's resource file holds, s.
pub const DEFAULT_RAMP_S: f64 = 0.05;

/// Which FMI standard the fixture is built for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FmiVersion {
    /// FMI 2.0: `binaries/linux64/`, `fmi2*` functions.
    Fmi2,
    /// FMI 3.0: `binaries/x86_64-linux/`, `fmi3*` functions.
    Fmi3,
}

impl FmiVersion {
    /// The binaries directory of this version's Linux x86-64 platform.
    pub fn platform_dir(self) -> &'static str {
        match self {
            FmiVersion::Fmi2 => "linux64",
            FmiVersion::Fmi3 => "x86_64-linux",
        }
    }

    fn number(self) -> u8 {
        match self {
            FmiVersion::Fmi2 => 2,
            FmiVersion::Fmi3 => 3,
        }
    }
}

/// Which interfaces the modelDescription declares.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Interface {
    /// `CoSimulation` only (a valid law).
    #[default]
    CoSimulation,
    /// `ModelExchange` only (refused).
    ModelExchangeOnly,
    /// Both (accepted: skyloop uses the co-simulation interface).
    Both,
}

/// Which outputs the law has.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Outputs {
    /// `commanded_current_<damper>_a`, A.
    #[default]
    Currents,
    /// `desired_force_<damper>_n`, N (the C law computes skyhook forces: `-DC_LAW_FORCES`).
    Forces,
    /// Both sets (refused as ambiguous).
    Both,
}

/// A variable type in the modelDescription, spelled per version (`Real`/`Float64`,
/// `Integer`/`Int32`, …).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// FMI 2.0 `Real`, FMI 3.0 `Float64`.
    Real,
    /// FMI 3.0 `Float32` (FMI 2.0 has none: written as `Real`).
    Float32,
    /// FMI 2.0 `Integer`, FMI 3.0 `Int32`.
    Integer,
    /// `Boolean`.
    Boolean,
    /// `String`.
    String,
    /// `Enumeration` (without a type definition: only its element matters here).
    Enumeration,
}

/// What goes into `binaries/<platform>/c_law.so`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Binary {
    /// The compiled C law.
    #[default]
    Compiled,
    /// A text file (refused by the loader's ELF check).
    NotElf,
}

/// How to build the fixture; [`Variant::default`] is a valid law FMU.
#[derive(Debug, Clone, PartialEq)]
pub struct Variant {
    /// File name of the `.fmu` in the output directory (default `c_law_fmi2.fmu` /
    /// `c_law_fmi3.fmu`).
    pub file_name: Option<String>,
    /// Replaces the `fmiVersion` attribute (e.g. `"1.0"`, `"4.0"`).
    pub fmi_version_attr: Option<String>,
    /// Interfaces declared.
    pub interface: Interface,
    /// Puts the binary under `binaries/<this>/` instead of this version's Linux directory.
    pub platform_dir: Option<String>,
    /// Declares `needsExecutionTool="true"`.
    pub needs_execution_tool: bool,
    /// Declares `canBeInstantiatedOnlyOncePerProcess="true"`.
    pub once_per_process: bool,
    /// `DefaultExperiment stepSize`, s (default 0.001; `None`: no attribute).
    pub step_size_s: Option<f64>,
    /// FMI 3.0 `fixedInternalStepSize`, s (default none).
    pub fixed_internal_step_s: Option<f64>,
    /// Output set.
    pub outputs: Outputs,
    /// Variables left out of the modelDescription, by name.
    pub omit: Vec<String>,
    /// Variables whose type element is replaced, by name.
    pub retype: Vec<(String, VarType)>,
    /// Variables whose `causality` is replaced, by name.
    pub causality: Vec<(String, String)>,
    /// Variables renamed in the modelDescription (old, new); the binary is unchanged.
    pub rename: Vec<(String, String)>,
    /// Cuts the modelDescription in the middle of an element.
    pub damaged_xml: bool,
    /// Writes a GUID / instantiationToken the binary does not know (it refuses to
    /// instantiate, returning NULL).
    pub wrong_token: bool,
    /// A function of the binary left unexported (linker version script).
    pub hidden_function: Option<String>,
    /// What the binary is.
    pub binary: Binary,
    /// Declares `canGetAndSetFMUstate` (default true).
    pub can_get_and_set_state: bool,
    /// Declares `canSerializeFMUstate` (default true).
    pub can_serialize_state: bool,
    /// Content of `resources/c_law/ramp_s.txt`, s (default [`DEFAULT_RAMP_S`]); `None`: no
    /// resource file (the binary then refuses to instantiate).
    pub ramp_s: Option<f64>,
    /// Leaves modelDescription.xml out of the archive.
    pub without_model_description: bool,
}

impl Default for Variant {
    fn default() -> Self {
        Self {
            file_name: None,
            fmi_version_attr: None,
            interface: Interface::CoSimulation,
            platform_dir: None,
            needs_execution_tool: false,
            once_per_process: false,
            step_size_s: Some(0.001),
            fixed_internal_step_s: None,
            outputs: Outputs::Currents,
            omit: Vec::new(),
            retype: Vec::new(),
            causality: Vec::new(),
            rename: Vec::new(),
            damaged_xml: false,
            wrong_token: false,
            hidden_function: None,
            binary: Binary::Compiled,
            can_get_and_set_state: true,
            can_serialize_state: true,
            ramp_s: Some(DEFAULT_RAMP_S),
            without_model_description: false,
        }
    }
}

/// One variable of the fixture's modelDescription.
struct Var {
    name: String,
    vr: u32,
    ty: VarType,
    causality: String,
    variability: &'static str,
    start: Option<&'static str>,
    unit: Option<&'static str>,
    declared_type: Option<&'static str>,
    description: &'static str,
}

/// The damper names in output order.
const DAMPERS: [&str; 4] = ["right-1", "right-7", "left-1", "left-7"];

fn variables(outputs: Outputs) -> Vec<Var> {
    let input = |name: &str, vr: u32, unit: &'static str, description: &'static str| Var {
        name: name.to_string(),
        vr,
        ty: VarType::Real,
        causality: "input".to_string(),
        variability: "continuous",
        start: Some("0"),
        unit: Some(unit),
        declared_type: None,
        description,
    };
    let mut vars = vec![
        input("heave_rate_m_s", 0, "m/s", "body heave rate"),
        input("pitch_rate_rad_s", 1, "rad/s", "body pitch rate"),
        input("roll_rate_rad_s", 2, "rad/s", "body roll rate"),
    ];
    for (k, d) in DAMPERS.iter().enumerate() {
        vars.push(input(
            &format!("wheel_heave_rate_{d}_m_s"),
            3 + k as u32,
            "m/s",
            "road wheel heave rate at a damper",
        ));
    }
    vars.push(input("time_s", 7, "s", "time of the estimate"));
    let output = |name: String, vr: u32, declared: &'static str| Var {
        name,
        vr,
        ty: VarType::Real,
        causality: "output".to_string(),
        variability: "continuous",
        start: None,
        unit: None,
        declared_type: Some(declared),
        description: "the law's demand for a damper",
    };
    if matches!(outputs, Outputs::Currents | Outputs::Both) {
        for (k, d) in DAMPERS.iter().enumerate() {
            vars.push(output(
                format!("commanded_current_{d}_a"),
                OUTPUT_VR0 + k as u32,
                "Current",
            ));
        }
    }
    if matches!(outputs, Outputs::Forces | Outputs::Both) {
        let vr0 = if outputs == Outputs::Both {
            14
        } else {
            OUTPUT_VR0
        };
        for (k, d) in DAMPERS.iter().enumerate() {
            vars.push(output(
                format!("desired_force_{d}_n"),
                vr0 + k as u32,
                "Force",
            ));
        }
    }
    let param = |name: &str,
                 vr: u32,
                 ty: VarType,
                 variability: &'static str,
                 start: &'static str,
                 unit: Option<&'static str>,
                 description: &'static str| Var {
        name: name.to_string(),
        vr,
        ty,
        causality: "parameter".to_string(),
        variability,
        start: Some(start),
        unit,
        declared_type: None,
        description,
    };
    if outputs != Outputs::Forces {
        vars.push(param(
            "gain_a_per_m_s",
            20,
            VarType::Real,
            "tunable",
            "4",
            None,
            "current per body velocity, A/(m/s)",
        ));
    }
    if outputs != Outputs::Currents {
        vars.push(param(
            "sky_damping_n_s_m",
            25,
            VarType::Real,
            "tunable",
            "2000",
            None,
            "skyhook damping, N/(m/s)",
        ));
    }
    vars.push(param(
        "time_constant_s",
        26,
        VarType::Real,
        "fixed",
        "0.005",
        Some("s"),
        "time constant of the output low-pass",
    ));
    vars.push(param(
        "fault_mode",
        21,
        VarType::Integer,
        "fixed",
        "0",
        None,
        "injected fault: 0 none, 1 NaN, 2 Error, 3 5 A, 4 busy 2 ms, 5 SIGSEGV, 6 malloc, 7 early return / Discard, 8 Fatal, 9 Warning, 10 terminate",
    ));
    vars.push(param(
        "fault_after_steps",
        22,
        VarType::Integer,
        "fixed",
        "0",
        None,
        "DoStep number (from 0) of the first faulty step",
    ));
    vars.push(param(
        "enabled",
        23,
        VarType::Boolean,
        "fixed",
        "true",
        None,
        "false: every demand is zero",
    ));
    vars.push(param(
        "label",
        24,
        VarType::String,
        "fixed",
        "c_law",
        None,
        "prefix of the FMU's log messages",
    ));
    vars.push(Var {
        name: "steps".to_string(),
        vr: 30,
        ty: VarType::Integer,
        causality: "local".to_string(),
        variability: "discrete",
        start: None,
        unit: None,
        declared_type: None,
        description: "DoSteps taken",
    });
    vars
}

/// Applies the variant's omissions, renames, retypes and causality changes.
fn apply_edits(mut vars: Vec<Var>, variant: &Variant) -> Vec<Var> {
    vars.retain(|v| !variant.omit.contains(&v.name));
    for v in &mut vars {
        if let Some((_, ty)) = variant.retype.iter().find(|(n, _)| *n == v.name) {
            v.ty = *ty;
            if *ty != VarType::Real && *ty != VarType::Float32 {
                v.unit = None;
                v.declared_type = None;
                if v.variability == "continuous" {
                    v.variability = "discrete";
                }
            }
        }
        if let Some((_, c)) = variant.causality.iter().find(|(n, _)| *n == v.name) {
            v.causality = c.clone();
            if v.causality == "input" && v.start.is_none() {
                v.start = Some("0");
            }
        }
        if let Some((_, new)) = variant.rename.iter().find(|(old, _)| *old == v.name) {
            v.name = new.clone();
        }
    }
    vars
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn start_text(v: &Var) -> Option<String> {
    match (v.ty, v.start?) {
        // A Real retyped to Integer keeps an integer start.
        (VarType::Integer, s) => Some(s.split('.').next().unwrap_or("0").to_string()),
        (_, s) => Some(s.to_string()),
    }
}

fn interface_attrs(variant: &Variant, version: FmiVersion) -> String {
    let mut a = format!("modelIdentifier=\"{MODEL_IDENTIFIER}\"");
    if variant.needs_execution_tool {
        a.push_str(" needsExecutionTool=\"true\"");
    }
    if variant.once_per_process {
        a.push_str(" canBeInstantiatedOnlyOncePerProcess=\"true\"");
    }
    let (get_set, serialize) = match version {
        FmiVersion::Fmi2 => ("canGetAndSetFMUstate", "canSerializeFMUstate"),
        FmiVersion::Fmi3 => ("canGetAndSetFMUState", "canSerializeFMUState"),
    };
    let _ = write!(
        a,
        " {get_set}=\"{}\" {serialize}=\"{}\"",
        variant.can_get_and_set_state, variant.can_serialize_state
    );
    a
}

/// The modelDescription.xml of the variant.
fn model_description(version: FmiVersion, variant: &Variant) -> String {
    let vars = apply_edits(variables(variant.outputs), variant);
    let fmi_version = variant
        .fmi_version_attr
        .clone()
        .unwrap_or_else(|| format!("{}.0", version.number()));
    let token = if variant.wrong_token {
        "{00000000-0000-0000-0000-000000000000}"
    } else {
        TOKEN
    };
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let token_attr = match version {
        FmiVersion::Fmi2 => "guid",
        FmiVersion::Fmi3 => "instantiationToken",
    };
    let _ = writeln!(
        x,
        "<fmiModelDescription fmiVersion=\"{fmi_version}\" modelName=\"c_law\" \
         {token_attr}=\"{token}\" description=\"skyhook-flavoured test law, hand-written in C\" \
         generationTool=\"skyloop test-support (hand-written C)\" variableNamingConvention=\"flat\">"
    );
    let attrs = interface_attrs(variant, version);
    if variant.interface != Interface::ModelExchangeOnly {
        let mut cs = format!("{attrs} canHandleVariableCommunicationStepSize=\"true\"");
        if version == FmiVersion::Fmi3 {
            if let Some(h) = variant.fixed_internal_step_s {
                let _ = write!(cs, " fixedInternalStepSize=\"{h}\"");
            }
        }
        let _ = writeln!(x, "  <CoSimulation {cs}/>");
    }
    if variant.interface != Interface::CoSimulation {
        let _ = writeln!(x, "  <ModelExchange {attrs}/>");
    }
    // Units: the inputs carry `unit` themselves, the outputs through a declared type, so
    // that the importer is exercised on both.
    match version {
        FmiVersion::Fmi2 => {
            x.push_str(
                "  <UnitDefinitions>\n    <Unit name=\"m/s\"><BaseUnit m=\"1\" s=\"-1\"/></Unit>\n    \
                 <Unit name=\"rad/s\"><BaseUnit rad=\"1\" s=\"-1\"/></Unit>\n    \
                 <Unit name=\"s\"><BaseUnit s=\"1\"/></Unit>\n    \
                 <Unit name=\"A\"><BaseUnit A=\"1\"/></Unit>\n    \
                 <Unit name=\"N\"><BaseUnit kg=\"1\" m=\"1\" s=\"-2\"/></Unit>\n  </UnitDefinitions>\n",
            );
            x.push_str(
                "  <TypeDefinitions>\n    <SimpleType name=\"Current\"><Real quantity=\"ElectricCurrent\" unit=\"A\"/></SimpleType>\n    \
                 <SimpleType name=\"Force\"><Real quantity=\"Force\" unit=\"N\"/></SimpleType>\n  </TypeDefinitions>\n",
            );
        }
        FmiVersion::Fmi3 => {
            x.push_str(
                "  <UnitDefinitions>\n    <Unit name=\"m/s\"><BaseUnit m=\"1\" s=\"-1\"/></Unit>\n    \
                 <Unit name=\"rad/s\"><BaseUnit rad=\"1\" s=\"-1\"/></Unit>\n    \
                 <Unit name=\"s\"><BaseUnit s=\"1\"/></Unit>\n    \
                 <Unit name=\"A\"><BaseUnit A=\"1\"/></Unit>\n    \
                 <Unit name=\"N\"><BaseUnit kg=\"1\" m=\"1\" s=\"-2\"/></Unit>\n  </UnitDefinitions>\n",
            );
            x.push_str(
                "  <TypeDefinitions>\n    <Float64Type name=\"Current\" quantity=\"ElectricCurrent\" unit=\"A\"/>\n    \
                 <Float64Type name=\"Force\" quantity=\"Force\" unit=\"N\"/>\n  </TypeDefinitions>\n",
            );
        }
    }
    let mut experiment = String::from("startTime=\"0\"");
    if let Some(h) = variant.step_size_s {
        let _ = write!(experiment, " stepSize=\"{h}\"");
    }
    let _ = writeln!(x, "  <DefaultExperiment {experiment}/>");
    x.push_str("  <ModelVariables>\n");
    match version {
        FmiVersion::Fmi2 => write_fmi2_variables(&mut x, &vars),
        FmiVersion::Fmi3 => write_fmi3_variables(&mut x, &vars),
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs: Vec<(usize, &Var)> = vars
        .iter()
        .enumerate()
        .filter(|(_, v)| v.causality == "output")
        .collect();
    match version {
        FmiVersion::Fmi2 => {
            if !outputs.is_empty() {
                x.push_str("    <Outputs>\n");
                for (i, _) in &outputs {
                    let _ = writeln!(x, "      <Unknown index=\"{}\"/>", i + 1);
                }
                x.push_str("    </Outputs>\n    <InitialUnknowns>\n");
                for (i, _) in &outputs {
                    let _ = writeln!(x, "      <Unknown index=\"{}\"/>", i + 1);
                }
                x.push_str("    </InitialUnknowns>\n");
            }
        }
        FmiVersion::Fmi3 => {
            for (_, v) in &outputs {
                let _ = writeln!(x, "    <Output valueReference=\"{}\"/>", v.vr);
            }
            for (_, v) in &outputs {
                let _ = writeln!(x, "    <InitialUnknown valueReference=\"{}\"/>", v.vr);
            }
        }
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    if variant.damaged_xml {
        let cut = x.find("<ModelVariables>").unwrap_or(x.len() / 2) + 60;
        x.truncate(cut.min(x.len()));
    }
    x
}

fn write_fmi2_variables(x: &mut String, vars: &[Var]) {
    for v in vars {
        let _ = write!(
            x,
            "    <ScalarVariable name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
            xml_escape(&v.name),
            v.vr,
            xml_escape(v.description),
            v.causality,
            v.variability
        );
        if v.causality == "output" {
            x.push_str(" initial=\"calculated\"");
        }
        x.push('>');
        let element = match v.ty {
            VarType::Real | VarType::Float32 => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
            VarType::Enumeration => "Enumeration",
        };
        let _ = write!(x, "<{element}");
        if let Some(t) = v.declared_type {
            let _ = write!(x, " declaredType=\"{t}\"");
        }
        if let Some(u) = v.unit {
            let _ = write!(x, " unit=\"{u}\"");
        }
        if let Some(s) = start_text(v) {
            let _ = write!(x, " start=\"{}\"", xml_escape(&s));
        }
        x.push_str("/></ScalarVariable>\n");
    }
}

fn write_fmi3_variables(x: &mut String, vars: &[Var]) {
    x.push_str(
        "    <Float64 name=\"time\" valueReference=\"100\" causality=\"independent\" variability=\"continuous\" description=\"simulation time\"/>\n",
    );
    for v in vars {
        let element = match v.ty {
            VarType::Real => "Float64",
            VarType::Float32 => "Float32",
            VarType::Integer => "Int32",
            VarType::Boolean => "Boolean",
            VarType::String => "String",
            VarType::Enumeration => "Enumeration",
        };
        let _ = write!(
            x,
            "    <{element} name=\"{}\" valueReference=\"{}\" description=\"{}\" causality=\"{}\" variability=\"{}\"",
            xml_escape(&v.name),
            v.vr,
            xml_escape(v.description),
            v.causality,
            v.variability
        );
        if v.causality == "output" {
            x.push_str(" initial=\"calculated\"");
        }
        if let Some(t) = v.declared_type {
            let _ = write!(x, " declaredType=\"{t}\"");
        }
        if let Some(u) = v.unit {
            let _ = write!(x, " unit=\"{u}\"");
        }
        match (v.ty, start_text(v)) {
            (VarType::String, Some(s)) => {
                let _ = writeln!(x, "><Start value=\"{}\"/></String>", xml_escape(&s));
            }
            (_, Some(s)) => {
                let _ = writeln!(x, " start=\"{}\"/>", xml_escape(&s));
            }
            (_, None) => x.push_str("/>\n"),
        }
    }
}

/// The system C compiler (`$CC` or `cc`), or why there is none.
fn c_compiler() -> Result<String, String> {
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".to_string());
    match Command::new(&cc).arg("--version").output() {
        Ok(o) if o.status.success() => Ok(cc),
        _ => Err(format!("SKIPPED: no C compiler (`{cc}`) on this machine")),
    }
}

/// The FMPy environment's python, or why there is none (as a skip); asked once per
/// process (each ask runs the install script and imports FMPy: about a second).
fn python() -> Result<PathBuf, String> {
    static PYTHON: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    PYTHON
        .get_or_init(|| fmpy::python().map_err(|e| format!("SKIPPED: FMPy is not available: {e}")))
        .clone()
}

/// FMPy's FMI headers, or why there are none (as a skip); asked once per process.
fn headers() -> Result<PathBuf, String> {
    static HEADERS: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    HEADERS
        .get_or_init(|| {
            fmpy::fmi_headers().map_err(|e| format!("SKIPPED: FMPy's FMI headers: {e}"))
        })
        .clone()
}

/// The source of the fixture law.
pub fn c_law_source() -> PathBuf {
    fmpy::repo_root().join("test-support/fixtures/fmu/c_law.c")
}

/// Builds the fixture law FMU for `version` as `variant` says into `dir` (which must
/// exist) and returns the path of the `.fmu`. `Err` starting with `SKIPPED:` when the C
/// compiler or FMPy is absent; any other `Err` is a failure of the build.
pub fn build_c_law_fmu(
    dir: &Path,
    version: FmiVersion,
    variant: &Variant,
) -> Result<PathBuf, String> {
    let cc = c_compiler()?;
    let headers = headers()?;
    let python = python()?;
    let file_name = variant
        .file_name
        .clone()
        .unwrap_or_else(|| format!("c_law_fmi{}.fmu", version.number()));
    let tree = dir.join(format!("{file_name}.tree"));
    let _ = std::fs::remove_dir_all(&tree);
    let platform = variant
        .platform_dir
        .clone()
        .unwrap_or_else(|| version.platform_dir().to_string());
    let bin_dir = tree.join("binaries").join(&platform);
    std::fs::create_dir_all(&bin_dir).map_err(|e| format!("{}: {e}", bin_dir.display()))?;
    let binary = bin_dir.join(format!("{MODEL_IDENTIFIER}.so"));
    match variant.binary {
        Binary::Compiled => compile(&cc, &headers, version, variant, &tree, &binary)?,
        Binary::NotElf => write(&binary, b"this is not a shared library\n")?,
    }
    if let Some(ramp_s) = variant.ramp_s {
        let resources = tree.join("resources/c_law");
        std::fs::create_dir_all(&resources).map_err(|e| format!("{}: {e}", resources.display()))?;
        write(
            &resources.join("ramp_s.txt"),
            format!("{ramp_s}\n").as_bytes(),
        )?;
    }
    if !variant.without_model_description {
        write(
            &tree.join("modelDescription.xml"),
            model_description(version, variant).as_bytes(),
        )?;
    }
    let fmu = dir.join(&file_name);
    run_python(&python, ZIP_TREE_PY, &[tree.as_os_str(), fmu.as_os_str()])?;
    Ok(fmu)
}

/// The directory the archive `fmu` was zipped from, left in place by
/// [`build_c_law_fmu`] (its compiled binary is `binaries/<platform>/c_law.so`).
pub fn tree_of(fmu: &Path) -> PathBuf {
    let name = fmu
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    fmu.with_file_name(format!("{name}.tree"))
}

fn compile(
    cc: &str,
    headers: &Path,
    version: FmiVersion,
    variant: &Variant,
    tree: &Path,
    out: &Path,
) -> Result<(), String> {
    let mut cmd = Command::new(cc);
    cmd.args([
        "-std=c11",
        "-O2",
        "-Wall",
        "-Wextra",
        "-Werror",
        // The tests recompute the law in Rust and compare bit for bit: no fused
        // multiply-adds.
        "-ffp-contract=off",
        "-fPIC",
        "-shared",
        "-fvisibility=hidden",
    ])
    .arg(format!("-DFMI_VERSION={}", version.number()))
    .arg(format!("-DC_LAW_TOKEN=\"{TOKEN}\""))
    .arg("-I")
    .arg(headers);
    if variant.outputs == Outputs::Forces {
        cmd.arg("-DC_LAW_FORCES");
    }
    if let Some(hidden) = &variant.hidden_function {
        let script = tree.join("exports.map");
        write(
            &script,
            format!("{{ global: *; local: {hidden}; }};\n").as_bytes(),
        )?;
        cmd.arg(format!("-Wl,--version-script={}", script.display()));
    }
    cmd.arg("-o").arg(out).arg(c_law_source()).arg("-lm");
    let o = cmd.output().map_err(|e| format!("cannot run {cc}: {e}"))?;
    if !o.status.success() {
        return Err(format!(
            "{cc} failed on {}:\n{}",
            c_law_source().display(),
            String::from_utf8_lossy(&o.stderr)
        ));
    }
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

fn run_python(python: &Path, script: &str, args: &[&std::ffi::OsStr]) -> Result<(), String> {
    let o = Command::new(python)
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .map_err(|e| format!("cannot run {}: {e}", python.display()))?;
    if !o.status.success() {
        return Err(format!(
            "python failed: {}",
            String::from_utf8_lossy(&o.stderr).trim()
        ));
    }
    Ok(())
}

/// Zips a directory tree (sorted, deflated) into an archive: `tree out`.
const ZIP_TREE_PY: &str = r#"
import os, sys, zipfile
tree, out = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(out, 'w', zipfile.ZIP_DEFLATED) as z:
    for root, dirs, files in os.walk(tree):
        dirs.sort()
        for f in sorted(files):
            p = os.path.join(root, f)
            z.write(p, os.path.relpath(p, tree))
"#;

/// Rewrites a good archive into a hostile one: `command source out args…`.
const HOSTILE_PY: &str = r#"
import struct, sys, warnings, zipfile
warnings.simplefilter('ignore')
cmd, src, out = sys.argv[1], sys.argv[2], sys.argv[3]
args = sys.argv[4:]

def copy(zout, skip=()):
    with zipfile.ZipFile(src) as zin:
        for info in zin.infolist():
            if info.filename not in skip:
                zout.writestr(info, zin.read(info.filename))

if cmd == 'entry':
    name, kind = args[0], args[1]
    with zipfile.ZipFile(out, 'w', zipfile.ZIP_DEFLATED) as z:
        copy(z)
        info = zipfile.ZipInfo(name)
        info.compress_type = zipfile.ZIP_DEFLATED
        if kind == 'symlink':
            info.create_system = 3
            info.external_attr = 0o120777 << 16
            z.writestr(info, args[2].encode())
        elif kind == 'bzip2':
            info.compress_type = zipfile.ZIP_BZIP2
            z.writestr(info, b'compressed with bzip2\n')
        else:
            z.writestr(info, b'hostile entry\n')
elif cmd == 'bomb':
    n = int(args[0])
    with zipfile.ZipFile(out, 'w', zipfile.ZIP_DEFLATED) as z:
        copy(z)
        info = zipfile.ZipInfo('resources/bomb.bin')
        info.compress_type = zipfile.ZIP_DEFLATED
        with z.open(info, 'w', force_zip64=n >= 0xFFFFFFFF) as f:
            chunk = b'\0' * (1 << 20)
            left = n
            while left > 0:
                f.write(chunk[:min(left, len(chunk))])
                left -= len(chunk)
elif cmd == 'lie':
    target, declared = args[0].encode(), int(args[1])
    with zipfile.ZipFile(out, 'w', zipfile.ZIP_DEFLATED) as z:
        copy(z)
    data = bytearray(open(out, 'rb').read())
    eocd = data.rfind(b'PK\x05\x06')
    pos = struct.unpack('<I', data[eocd + 16:eocd + 20])[0]
    found = False
    while data[pos:pos + 4] == b'PK\x01\x02':
        n, m, k = struct.unpack('<HHH', data[pos + 28:pos + 34])
        if bytes(data[pos + 46:pos + 46 + n]) == target:
            local = struct.unpack('<I', data[pos + 42:pos + 46])[0]
            struct.pack_into('<I', data, pos + 24, declared)
            struct.pack_into('<I', data, local + 22, declared)
            found = True
        pos += 46 + n + m + k
    if not found:
        sys.exit('no entry ' + args[0])
    open(out, 'wb').write(data)
elif cmd == 'pad':
    total = int(args[0])
    with zipfile.ZipFile(src) as zin:
        md = zin.read('modelDescription.xml')
    head, rest = md.split(b'?>', 1)
    pad = max(0, total - len(md) - 7)
    md = head + b'?>\n<!--' + b' ' * pad + b'-->' + rest
    with zipfile.ZipFile(out, 'w', zipfile.ZIP_DEFLATED) as z:
        copy(z, skip=('modelDescription.xml',))
        z.writestr(zipfile.ZipInfo('modelDescription.xml'), md, compress_type=zipfile.ZIP_STORED)
else:
    sys.exit('unknown command ' + cmd)
"#;

/// Kinds of entry [`hostile_entry`] adds.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum HostileEntry {
    /// A regular file entry under this exact name: `../escape`, `/tmp/absolute`,
    /// `resources\evil`, or a name the archive already has (a duplicate).
    Named(String),
    /// A regular file entry under this name, compressed with bzip2 (zip method 12).
    Bzip2(String),
    /// A symbolic link entry (unix mode `0o120777`) named `name`, pointing at `target`.
    Symlink {
        /// The entry's name.
        name: String,
        /// The link's target.
        target: String,
    },
}

fn hostile(command: &str, source: &Path, out: &Path, args: &[&str]) -> Result<(), String> {
    let python = python()?;
    let mut all: Vec<&std::ffi::OsStr> =
        vec![command.as_ref(), source.as_os_str(), out.as_os_str()];
    all.extend(args.iter().map(|a| std::ffi::OsStr::new(*a)));
    run_python(&python, HOSTILE_PY, &all)
}

/// Copies the archive `source` to `out` with one more entry (`entry`); the rest is
/// unchanged, so an importer must refuse the whole archive for that one entry.
pub fn hostile_entry(source: &Path, out: &Path, entry: &HostileEntry) -> Result<(), String> {
    match entry {
        HostileEntry::Named(name) => hostile("entry", source, out, &[name, "file"]),
        HostileEntry::Bzip2(name) => hostile("entry", source, out, &[name, "bzip2"]),
        HostileEntry::Symlink { name, target } => {
            hostile("entry", source, out, &[name, "symlink", target])
        }
    }
}

/// Copies `source` to `out` with a zip bomb added: `resources/bomb.bin`, `bytes` zeros,
/// deflated (about 1000 : 1).
pub fn hostile_zip_bomb(source: &Path, out: &Path, bytes: u64) -> Result<(), String> {
    hostile("bomb", source, out, &[&bytes.to_string()])
}

/// Copies `source` to `out` with the declared uncompressed size of `entry` (in its local
/// header and in the central directory) replaced by `declared_bytes`: a header that lies.
pub fn hostile_lying_size(
    source: &Path,
    out: &Path,
    entry: &str,
    declared_bytes: u32,
) -> Result<(), String> {
    hostile("lie", source, out, &[entry, &declared_bytes.to_string()])
}

/// Copies `source` to `out` with its modelDescription.xml padded by a comment to about
/// `bytes` bytes, stored uncompressed (so that no compression ratio limit is what trips).
pub fn hostile_large_model_description(
    source: &Path,
    out: &Path,
    bytes: u64,
) -> Result<(), String> {
    hostile("pad", source, out, &[&bytes.to_string()])
}

/// Writes the first `keep_bytes` bytes of `source` to `out`: a truncated archive (its
/// central directory gone).
pub fn hostile_truncated(source: &Path, out: &Path, keep_bytes: usize) -> Result<(), String> {
    let bytes = std::fs::read(source).map_err(|e| format!("{}: {e}", source.display()))?;
    write(out, &bytes[..keep_bytes.min(bytes.len())])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_description_binds_every_skyloop_name() {
        let x = model_description(FmiVersion::Fmi2, &Variant::default());
        for name in [
            "heave_rate_m_s",
            "wheel_heave_rate_left-7_m_s",
            "time_s",
            "commanded_current_right-1_a",
            "gain_a_per_m_s",
        ] {
            assert!(x.contains(&format!("name=\"{name}\"")), "{name}");
        }
        assert!(!x.contains("desired_force"));
        let x3 = model_description(FmiVersion::Fmi3, &Variant::default());
        assert!(x3.contains("<Float64 name=\"time\""));
        assert!(x3.contains("instantiationToken"));
    }

    #[test]
    fn edits_apply_by_name() {
        let v = Variant {
            omit: vec!["commanded_current_left-7_a".into()],
            retype: vec![("commanded_current_right-1_a".into(), VarType::Integer)],
            causality: vec![("commanded_current_right-7_a".into(), "input".into())],
            rename: vec![("heave_rate_m_s".into(), "body_heave_velocity".into())],
            ..Variant::default()
        };
        let x = model_description(FmiVersion::Fmi2, &v);
        assert!(!x.contains("commanded_current_left-7_a"));
        assert!(x.contains("name=\"body_heave_velocity\""));
        assert!(x.contains(
            "name=\"commanded_current_right-7_a\" valueReference=\"11\" description=\"the law's demand for a damper\" causality=\"input\""
        ));
        assert!(x.contains("<Integer start=\"0\"/>") || x.contains("<Integer/>"));
    }
}

/// The fixtures judged by FMPy, the independent importer: its validation of the archive
/// and modelDescription finds nothing, and it simulates 20 steps of 1 ms.
#[cfg(test)]
mod fmpy_judges_the_fixture {
    use super::*;

    const CHECK_PY: &str = r#"
import sys
from fmpy import simulate_fmu
from fmpy.validation import validate_fmu
problems = validate_fmu(sys.argv[1])
if problems:
    sys.exit('validation: ' + '; '.join(problems))
r = simulate_fmu(sys.argv[1], start_time=0.0, stop_time=0.02, step_size=0.001, output_interval=0.001,
                 start_values={'heave_rate_m_s': 0.2, 'time_s': 1.0})
print(r['commanded_current_right-1_a'][-1])
"#;

    #[test]
    fn fmpy_validates_and_simulates_both_versions() {
        for version in [FmiVersion::Fmi2, FmiVersion::Fmi3] {
            let dir = std::env::temp_dir().join(format!(
                "skyloop-fixture-{}-{:?}",
                std::process::id(),
                version
            ));
            std::fs::create_dir_all(&dir).unwrap();
            let fmu = match build_c_law_fmu(&dir, version, &Variant::default()) {
                Ok(p) => p,
                Err(e) if e.starts_with("SKIPPED") => return eprintln!("{e}"),
                Err(e) => panic!("{e}"),
            };
            let python = python().unwrap();
            let o = Command::new(&python)
                .arg("-c")
                .arg(CHECK_PY)
                .arg(&fmu)
                .output()
                .unwrap();
            let _ = std::fs::remove_dir_all(&dir);
            assert!(
                o.status.success(),
                "{version:?}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let last: f64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
            // 0.2 m/s of body heave at gain 4 A/(m/s): 0.8 A, low-passed over 20 ms.
            assert!(last > 0.5 && last < 0.8, "{version:?}: {last}");
        }
    }
}
