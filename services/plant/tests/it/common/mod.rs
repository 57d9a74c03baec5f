//! What the plant's in-process tests share: the plant loop on the embedded vehicle and the
//! bump, over real ports, built one way for every test, and the command a test's stand-in
//! controller answers a measurement with.

use skyloop_model::sensors::Sensors;
use skyloop_model::{Plant, Road, VehicleModel};
use skyloop_plant::PlantLoop;
use skyloop_runtime::clock::now_ns;
use skyloop_runtime::ports::Ipc;
use skyloop_shared_types::config::embedded;
use skyloop_shared_types::messages::{Command, CommandStatus, Measurement, MessageHeader, Topic};

/// The plant loop on the bump with its ports on `ipc`, recording `ticks` ticks; the
/// reference loop's miss limit (20 ticks) and safe current (1 A).
pub fn bump_plant_loop(ipc: &Ipc, ticks: u64) -> PlantLoop {
    let model = VehicleModel::new(&embedded::vehicle()).unwrap();
    let scenario = embedded::scenario("bump").unwrap();
    let ports = (
        ipc.sender(Topic::Measurement).unwrap(),
        ipc.sender(Topic::Truth).unwrap(),
        ipc.receiver(Topic::Command).unwrap(),
    );
    let plant = Plant::new(model.clone(), Road::new(&scenario, &model));
    let sensors = Sensors::new(&embedded::sensors_or_file(None).unwrap(), &model).unwrap();
    PlantLoop::new(plant, sensors, ports, ticks, 20, 1.0)
}

/// The stand-in controller's Command{k} for Measurement{k}: `current_a` on every damper,
/// stamped now.
pub fn test_command(m: &Measurement, current_a: f64) -> Command {
    Command {
        header: MessageHeader::following(&m.header, now_ns()),
        current_a: [current_a; 4],
        law_name: Command::encode_law_name("test"),
        status: CommandStatus::default(),
        stamps: Default::default(),
    }
}
