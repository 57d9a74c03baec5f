"""FMPy's view of a skyloop FMU, for services/fmu-export/tests/it/fmpy.rs.

FMPy is the independent importer the FMUs are judged by. Each command prints one JSON
object on stdout; numbers go to a file as little-endian float64 bytes, so that the Rust
side compares them bit for bit (text would round them).

    fmpy_check.py validate FMU
        {"fmpy": version, "problems": [...]}  (fmpy.validation.validate_fmu)
    fmpy_check.py simulate FMU OUT STOP NAME=VALUE... -- OUTPUT...
        fmpy.simulate_fmu with the start values, the four currents held at 0 A as an
        input signal, output_interval 0.001 s; OUT holds the time column, then each
        output's column, each as float64 LE.  {"fmpy": ..., "rows": n}
    fmpy_check.py refused-step FMU
        simulate_fmu with a 1.5 ms output interval (not a whole number of ticks), with a
        logger: {"fmpy": ..., "error": str, "messages": [...]}
"""

import json
import sys

import fmpy
import numpy as np
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

CURRENTS = [
    "commanded_current_right-1_a",
    "commanded_current_right-7_a",
    "commanded_current_left-1_a",
    "commanded_current_left-7_a",
]


def parse_value(text):
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def validate(fmu):
    print(json.dumps({"fmpy": fmpy.__version__, "problems": validate_fmu(fmu)}))


def simulate(fmu, out, stop, assignments, outputs):
    start_values = {}
    for a in assignments:
        name, value = a.split("=", 1)
        start_values[name] = parse_value(value)
    signal = np.array(
        [(0.0,) + (0.0,) * len(CURRENTS), (stop,) + (0.0,) * len(CURRENTS)],
        dtype=[("time", np.float64)] + [(c, np.float64) for c in CURRENTS],
    )
    result = simulate_fmu(
        fmu,
        start_values=start_values,
        stop_time=stop,
        output_interval=0.001,
        input=signal,
        output=outputs,
    )
    columns = [result["time"]] + [result[name] for name in outputs]
    with open(out, "wb") as f:
        for c in columns:
            f.write(np.ascontiguousarray(c).astype("<f8").tobytes())
    print(json.dumps({"fmpy": fmpy.__version__, "rows": len(result)}))


def refused_step(fmu):
    messages = []
    version = read_model_description(fmu).fmiVersion

    if version == "2.0":
        def logger(component, instance_name, status, category, message):
            messages.append(message.decode("utf-8"))
    else:
        def logger(environment, status, category, message):
            messages.append(message.decode("utf-8"))

    error = ""
    try:
        simulate_fmu(fmu, stop_time=0.003, output_interval=0.0015, logger=logger)
    except Exception as e:  # FMPy raises FMICallException for the refused doStep
        error = str(e)
    print(json.dumps({"fmpy": fmpy.__version__, "error": error, "messages": messages}))


def main(argv):
    command = argv[1]
    if command == "validate":
        validate(argv[2])
    elif command == "simulate":
        split = argv.index("--")
        simulate(argv[2], argv[3], float(argv[4]), argv[5:split], argv[split + 1:])
    elif command == "refused-step":
        refused_step(argv[2])
    else:
        raise SystemExit(f"unknown command {command}")


if __name__ == "__main__":
    main(sys.argv)
