//! The words an FMU carries about itself: the model-level description of the
//! modelDescription (what the model is, when its outputs are evaluated, the ordering
//! caveat for importers) and `documentation/index.html`, that text and a table of every
//! variable.

use crate::fmi_version::FmiVersion;
use crate::kind::ExportKind;
use crate::variables::{Start, VariableTable};
use crate::xml::escape;
use std::fmt::Write as _;

/// The model-level description of an FMU of `kind` stepping ticks of `tick_s`.
pub fn summary(kind: ExportKind, tick_s: f64) -> String {
    let ms = tick_s * 1e3;
    match kind {
        ExportKind::Plant => format!(
            "The 2S1 tracked vehicle of skyloop (17 DOF: body heave, pitch, roll and 14 road \
             wheels; spiral-spring packages, four MR dampers, IMU and deflection sensors) on a \
             built-in road scenario. Co-simulation: a doStep of n x {ms} ms runs n ticks of \
             `skyloop sim` (any other step, or one not starting at the FMU's time, is \
             refused). At a communication point every output is skyloop sim's sample of that \
             tick with the input currents as currently set, which are applied over the next \
             tick(s); the sensors are sampled once per tick (at the first read of a sensor \
             output, or at the tick's start inside doStep). Set the inputs, then read the \
             outputs, then doStep: fed skyloop sim's applied currents this way the outputs \
             equal its samples bit for bit. An importer that reads the outputs before setting \
             the inputs (FMPy's simulate_fmu) sees accelerations and damper forces of the \
             previous currents (exact for constant currents)."
        ),
        ExportKind::Law(k) => format!(
            "The {} semi-active suspension law of skyloop: the code its native plugin steps. \
             Inputs: the vehicle state (17 positions, 17 rates) and time_s; outputs: the four \
             damper currents. A doStep of n x {ms} ms steps the law n times on the inputs as \
             set; the outputs are its last currents (before the first doStep: the law at rest) \
             and do not depend on the inputs of the same communication point.",
            k.name()
        ),
    }
}

/// `documentation/index.html`.
pub fn index_html(
    kind: ExportKind,
    fmi: FmiVersion,
    model_identifier: &str,
    tick_s: f64,
    variables: &VariableTable,
) -> String {
    let mut h = String::new();
    let title = escape(&kind.model_name());
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n\
         <title>{title}</title>\n</head>\n<body>\n<h1>{title}</h1>\n\
         <p>{fmi} co-simulation FMU <code>{}</code>, exported by skyloop-fmu-export {}.</p>\n\
         <p>{}</p>\n<h2>Variables</h2>\n<table>\n\
         <tr><th>name</th><th>value reference</th><th>causality</th><th>variability</th>\
         <th>type</th><th>unit</th><th>start</th><th>description</th></tr>\n",
        escape(model_identifier),
        env!("CARGO_PKG_VERSION"),
        escape(&summary(kind, tick_s)),
    );
    for v in variables.for_version(fmi) {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>\
             <td>{}</td><td>{}</td><td>{}</td></tr>",
            escape(&v.name),
            v.value_reference,
            v.causality.as_str(),
            v.variability.as_str(),
            v.var_type.element(fmi),
            v.unit.unwrap_or(""),
            escape(&v.start.as_ref().map(Start::to_string).unwrap_or_default()),
            escape(&v.description),
        );
    }
    h.push_str("</table>\n</body>\n</html>\n");
    h
}

#[cfg(test)]
mod tests {
    use super::*;
    use skyloop_shared_types::config::embedded;

    #[test]
    fn the_page_lists_every_variable_of_its_version() {
        let t = VariableTable::plant(&embedded::vehicle());
        let page = index_html(ExportKind::Plant, FmiVersion::V2, "skyloop_2s1", 1e-3, &t);
        for v in t.for_version(FmiVersion::V2) {
            assert!(
                page.contains(&format!("<code>{}</code>", v.name)),
                "{}",
                v.name
            );
        }
        assert!(!page.contains("<code>time</code>"));
        assert!(summary(ExportKind::Plant, 1e-3).contains("n x 1 ms"));
    }
}
