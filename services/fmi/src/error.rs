//! Why an FMU was refused, or why a call into it failed off the loop: one variant per
//! refusal of [`FmuLawLibrary::open`](crate::FmuLawLibrary::open) and
//! [`FmuLawLibrary::instantiate`](crate::FmuLawLibrary::instantiate), each message one
//! line naming the FMU file, the entry or variable, and the reason. (A fault of the
//! per-tick step is not an `FmuError`: it is a `StepFault` with an inline message, so
//! that it allocates nothing.)

use std::path::PathBuf;

/// An FMU law was refused, or an off-loop call into it failed.
#[derive(Debug, thiserror::Error)]
pub enum FmuError {
    /// The FMU file could not be read.
    #[error("FMU `{}`: cannot read the file: {source}", fmu.display())]
    Read {
        /// The FMU file.
        fmu: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The archive is larger than [`FmuLimits::max_archive_bytes`](crate::FmuLimits).
    #[error("FMU `{}` is {size_bytes} bytes, more than the {max_bytes} bytes an FMU may have", fmu.display())]
    ArchiveTooLarge {
        /// The FMU file.
        fmu: PathBuf,
        /// Its size (or the bytes read before giving up), bytes.
        size_bytes: u64,
        /// The limit, bytes.
        max_bytes: u64,
    },
    /// Not a zip archive, or a truncated one, or one whose central directory or an
    /// entry's data is corrupt.
    #[error("FMU `{}`: damaged archive: {reason}", fmu.display())]
    DamagedArchive {
        /// The FMU file.
        fmu: PathBuf,
        /// What the zip reader found.
        reason: String,
    },
    /// More entries than [`FmuLimits::max_entries`](crate::FmuLimits).
    #[error("FMU `{}` has {entries} entries, more than the {max_entries} allowed", fmu.display())]
    TooManyEntries {
        /// The FMU file.
        fmu: PathBuf,
        /// Entries in its central directory.
        entries: usize,
        /// The limit.
        max_entries: usize,
    },
    /// An entry name that could escape the extraction directory or is not a plain
    /// relative path: absolute, with a `..` component, a backslash or a NUL. The whole
    /// FMU is refused, whether or not the entry would be extracted.
    #[error("FMU `{}`: entry `{entry}` is refused: {reason}", fmu.display())]
    UnsafeEntryName {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry's name (NUL shown as `\0`).
        entry: String,
        /// Which rule it breaks.
        reason: &'static str,
    },
    /// An entry that is a symbolic link (unix mode `S_IFLNK`).
    #[error("FMU `{}`: entry `{entry}` is a symbolic link; an FMU may hold none", fmu.display())]
    SymlinkEntry {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry's name.
        entry: String,
    },
    /// Two entries with the same name (a reader would see only one of them).
    #[error("FMU `{}`: the archive holds two entries named `{entry}`", fmu.display())]
    DuplicateEntry {
        /// The FMU file.
        fmu: PathBuf,
        /// The name.
        entry: String,
    },
    /// An entry compressed with a method other than stored or deflate.
    #[error("FMU `{}`: entry `{entry}` is compressed with {method}; skyloop reads stored and deflated entries only", fmu.display())]
    UnsupportedCompression {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry's name.
        entry: String,
        /// The method's name.
        method: String,
    },
    /// An encrypted entry.
    #[error("FMU `{}`: entry `{entry}` is encrypted", fmu.display())]
    EncryptedEntry {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry's name.
        entry: String,
    },
    /// An entry whose declared or actual decompressed size is over
    /// [`FmuLimits::max_entry_bytes`](crate::FmuLimits) (or, for modelDescription.xml,
    /// [`FmuLimits::max_model_description_bytes`](crate::FmuLimits)).
    #[error("FMU `{}`: entry `{entry}` is {size_bytes} bytes decompressed, more than the {max_bytes} allowed", fmu.display())]
    EntryTooLarge {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry's name.
        entry: String,
        /// Its declared size, or the bytes read before giving up.
        size_bytes: u64,
        /// The limit.
        max_bytes: u64,
    },
    /// A zip bomb: an entry that decompresses to more than
    /// [`FmuLimits::max_ratio`](crate::FmuLimits) times its compressed size.
    #[error("FMU `{}`: entry `{entry}` would decompress {ratio:.0} times its compressed size ({size_bytes} bytes from {compressed_bytes}), more than the {max_ratio:.0} allowed", fmu.display())]
    CompressionRatio {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry's name.
        entry: String,
        /// Declared decompressed size, bytes.
        size_bytes: u64,
        /// Compressed size, bytes.
        compressed_bytes: u64,
        /// Their ratio.
        ratio: f64,
        /// The limit.
        max_ratio: f64,
    },
    /// An entry that decompressed to more bytes than its header declares.
    #[error("FMU `{}`: entry `{entry}` decompresses to more than the {declared_bytes} bytes its header declares", fmu.display())]
    EntryLargerThanDeclared {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry's name.
        entry: String,
        /// The declared size, bytes.
        declared_bytes: u64,
    },
    /// The entries together decompress to more than
    /// [`FmuLimits::max_total_bytes`](crate::FmuLimits).
    #[error("FMU `{}`: its entries decompress to {total_bytes} bytes, more than the {max_bytes} allowed", fmu.display())]
    TotalTooLarge {
        /// The FMU file.
        fmu: PathBuf,
        /// Declared total (or the bytes decompressed so far), bytes.
        total_bytes: u64,
        /// The limit.
        max_bytes: u64,
    },
    /// No `modelDescription.xml` at the archive's root.
    #[error("FMU `{}` has no modelDescription.xml at its root", fmu.display())]
    MissingModelDescription {
        /// The FMU file.
        fmu: PathBuf,
    },
    /// `modelDescription.xml` is not well-formed, not UTF-8, or does not follow the FMI
    /// schema (as fmi-schema reads it; a panic inside it is caught and reported here).
    #[error("FMU `{}`: damaged modelDescription.xml: {reason}", fmu.display())]
    DamagedModelDescription {
        /// The FMU file.
        fmu: PathBuf,
        /// What is wrong, with the line and column where the XML tokenizer knows them.
        reason: String,
    },
    /// An FMI version other than 2.0 or 3.x.
    #[error("FMU `{}` is FMI {version}; skyloop loads FMI 2.0 and 3.x co-simulation FMUs", fmu.display())]
    UnsupportedFmiVersion {
        /// The FMU file.
        fmu: PathBuf,
        /// The `fmiVersion` attribute.
        version: String,
    },
    /// The FMU implements model exchange only.
    #[error("FMU `{}` implements model exchange only; skyloop needs a co-simulation FMU (export it with the co-simulation interface and a fixed-step solver)", fmu.display())]
    NoCoSimulation {
        /// The FMU file.
        fmu: PathBuf,
    },
    /// No binary for Linux x86-64 in the archive.
    #[error("FMU `{}` has no binary for this platform ({expected}); it has: {present}", fmu.display())]
    NoBinaryForPlatform {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry skyloop needs, e.g. `binaries/linux64/c_law.so`.
        expected: String,
        /// What `binaries/` holds, comma-separated (`none` if nothing).
        present: String,
    },
    /// `needsExecutionTool="true"`: the FMU needs its authoring tool running beside it.
    #[error("FMU `{}` declares needsExecutionTool=\"true\": it needs its authoring tool at run time, which the controller cannot provide", fmu.display())]
    NeedsExecutionTool {
        /// The FMU file.
        fmu: PathBuf,
    },
    /// `canBeInstantiatedOnlyOncePerProcess="true"`: a swap runs the old and the new
    /// instance side by side.
    #[error("FMU `{}` declares canBeInstantiatedOnlyOncePerProcess=\"true\": a swap runs the old and the new instance side by side in one process", fmu.display())]
    OncePerProcess {
        /// The FMU file.
        fmu: PathBuf,
    },
    /// A fixed step that does not divide the loop's 1 ms period.
    #[error("FMU `{}`: its fixed step {step_ms} ms does not divide the loop's 1 ms period ({source_attr})", fmu.display())]
    FixedStep {
        /// The FMU file.
        fmu: PathBuf,
        /// The step, ms, as text (`0.3`).
        step_ms: String,
        /// Where it is declared (`fixedInternalStepSize` or `DefaultExperiment stepSize`).
        source_attr: &'static str,
    },
    /// The parameter file is not valid RON for [`FmuLawParams`](crate::FmuLawParams).
    #[error("{message}")]
    ParamsSyntax {
        /// `<file>:<line>:<column>: <message>`.
        message: String,
    },
    /// A field of the parameter file is refused.
    #[error("{origin}:{line}: {field}: {reason}")]
    Params {
        /// The parameter file.
        origin: String,
        /// Line of the field, 1-based.
        line: usize,
        /// The field, e.g. `parameters."gain_a_per_m_s"`.
        field: String,
        /// Why.
        reason: String,
    },
    /// An FMU input that is not one of the 35 signals skyloop provides.
    #[error("FMU `{}`: input `{name}` is not a signal skyloop provides; rename it in the params file: (rename: {{\"{name}\": \"<signal>\"}}) with <signal> one of {known}", fmu.display())]
    UnknownInput {
        /// The FMU file.
        fmu: PathBuf,
        /// The input's name (after any rename).
        name: String,
        /// The signals skyloop provides, comma-separated.
        known: String,
    },
    /// An input bound by name whose type is not Real/Float64.
    #[error("FMU `{}`: input `{name}` is {found}; skyloop provides {expected}", fmu.display())]
    InputType {
        /// The FMU file.
        fmu: PathBuf,
        /// The input's name.
        name: String,
        /// Its type.
        found: String,
        /// `Real` (FMI 2.0) or `Float64` (FMI 3.0).
        expected: &'static str,
    },
    /// Two FMU variables bound to one skyloop signal (after renaming).
    #[error("FMU `{}`: `{first}` and `{second}` would both be bound to `{signal}`", fmu.display())]
    DuplicateBinding {
        /// The FMU file.
        fmu: PathBuf,
        /// The skyloop signal.
        signal: String,
        /// One FMU variable.
        first: String,
        /// The other.
        second: String,
    },
    /// Neither the four currents nor the four desired forces are outputs.
    #[error("FMU `{}` has neither the four current outputs ({currents}, A) nor the four desired-force outputs ({forces}, N)", fmu.display())]
    NoOutputs {
        /// The FMU file.
        fmu: PathBuf,
        /// The current names.
        currents: String,
        /// The force names.
        forces: String,
    },
    /// Both output sets are declared.
    #[error("FMU `{}` is ambiguous: it has current outputs (`{current}`) and desired-force outputs (`{force}`); keep one set", fmu.display())]
    AmbiguousOutputs {
        /// The FMU file.
        fmu: PathBuf,
        /// A current output it has.
        current: String,
        /// A force output it has.
        force: String,
    },
    /// One output of the chosen set is missing.
    #[error("FMU `{}` has no output `{name}` ({unit}); it has the others of its set", fmu.display())]
    MissingOutput {
        /// The FMU file.
        fmu: PathBuf,
        /// The missing signal.
        name: String,
        /// Its unit.
        unit: &'static str,
    },
    /// One output of the chosen set has the wrong type.
    #[error("FMU `{}`: output `{name}` is {found}; skyloop reads {expected}", fmu.display())]
    OutputType {
        /// The FMU file.
        fmu: PathBuf,
        /// The output's name.
        name: String,
        /// Its type.
        found: String,
        /// `Real` (FMI 2.0) or `Float64` (FMI 3.0).
        expected: &'static str,
    },
    /// A variable with an output's name that is not declared an output.
    #[error("FMU `{}`: `{name}` is declared with causality `{causality}`; skyloop reads it as an output", fmu.display())]
    OutputCausality {
        /// The FMU file.
        fmu: PathBuf,
        /// The variable's name.
        name: String,
        /// Its causality.
        causality: String,
    },
    /// The private resources directory could not be made or filled.
    #[error("FMU `{}`: cannot unpack its resources into `{}`: {source}", fmu.display(), dir.display())]
    Resources {
        /// The FMU file.
        fmu: PathBuf,
        /// The file or directory that failed.
        dir: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The binary was refused by the private copy's checks or the dynamic loader.
    #[error("FMU `{}`: its binary `{entry}` is refused: {source}", fmu.display())]
    Binary {
        /// The FMU file.
        fmu: PathBuf,
        /// The entry, e.g. `binaries/linux64/c_law.so`.
        entry: String,
        /// The loader's refusal (boxed: it is large, and rare).
        source: Box<skyloop_law_abi::PluginError>,
    },
    /// A function skyloop calls is not exported by the binary.
    #[error("FMU `{}`: its binary does not export `{function}`: {message}", fmu.display())]
    MissingFunction {
        /// The FMU file.
        fmu: PathBuf,
        /// The function.
        function: &'static str,
        /// The loader's message.
        message: String,
    },
    /// Instantiation returned NULL.
    #[error("FMU `{}`: {function} returned NULL{messages}", fmu.display())]
    Instantiate {
        /// The FMU file.
        fmu: PathBuf,
        /// `fmi2Instantiate` or `fmi3InstantiateCoSimulation`.
        function: &'static str,
        /// `: ` and the FMU's log messages, `; `-separated (empty if it logged none).
        messages: String,
    },
    /// A non-OK status from setting a parameter, setting up, or initialising.
    #[error("FMU `{}`: {function}{what} returned {status}{messages}", fmu.display())]
    Setup {
        /// The FMU file.
        fmu: PathBuf,
        /// The function.
        function: &'static str,
        /// ` of <parameter>` for a parameter, else empty.
        what: String,
        /// The status.
        status: crate::FmiStatus,
        /// `: ` and the FMU's log messages (empty if none).
        messages: String,
    },
    /// An off-loop state call (get, set, serialise) failed.
    #[error("FMU `{}`: {function} returned {status}{messages}", fmu.display())]
    State {
        /// The FMU file.
        fmu: PathBuf,
        /// The function.
        function: &'static str,
        /// The status.
        status: crate::FmiStatus,
        /// `: ` and the FMU's log messages (empty if none).
        messages: String,
    },
    /// The FMU does not declare the capability the call needs.
    #[error("FMU `{}` does not declare {capability}", fmu.display())]
    NotCapable {
        /// The FMU file.
        fmu: PathBuf,
        /// The capability attribute, e.g. `canGetAndSetFMUstate="true"`.
        capability: &'static str,
    },
    /// A saved state that this instance did not make, or that was freed.
    #[error("FMU `{}`: no saved state {id} in this instance", fmu.display())]
    UnknownState {
        /// The FMU file.
        fmu: PathBuf,
        /// The state's id.
        id: u64,
    },
    /// Serialised state bytes that are not skyloop's wrapping of an FMU state.
    #[error("FMU `{}`: the serialised state is not one skyloop wrote: {reason}", fmu.display())]
    BadSerializedState {
        /// The FMU file.
        fmu: PathBuf,
        /// What is wrong.
        reason: &'static str,
    },
    /// The instance failed earlier (an Error or Fatal status) and is not called again.
    #[error("FMU `{}`: the instance failed earlier ({reason}) and is not called again", fmu.display())]
    Failed {
        /// The FMU file.
        fmu: PathBuf,
        /// Why.
        reason: &'static str,
    },
}
