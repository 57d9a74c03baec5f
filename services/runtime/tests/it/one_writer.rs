//! One writer per topic (issue 12), with real iceoryx2 ports in one process: a second
//! publisher on a loop topic fails at port creation; a service that another program made
//! with room for more writers is refused; and a receiver on a topic that does admit two
//! publishers follows one writer, drops and counts the other's samples, and takes the
//! next writer only after the first has gone.

use skyloop_runtime::ports::{remove_instance_leftovers, Ipc, PortError};
use skyloop_shared_types::messages::{Command, CommandStatus, MessageHeader, Topic};

fn command(tick: u64) -> Command {
    Command {
        header: MessageHeader {
            tick,
            ..Default::default()
        },
        current_a: [0.5; 4],
        law_name: Command::encode_law_name("one-writer"),
        status: CommandStatus::default(),
        stamps: Default::default(),
    }
}

fn instance(test: &str) -> String {
    format!("onewriter{}{test}", std::process::id())
}

#[test]
fn a_second_publisher_on_a_loop_topic_fails_at_port_creation() {
    let name = instance("second");
    {
        let first = Ipc::new(&name, "controller").unwrap();
        let second = Ipc::new(&name, "intruder").unwrap();
        let _writer = first.sender::<Command>(Topic::Command).unwrap();
        let e = second.sender::<Command>(Topic::Command).err().unwrap();
        assert!(matches!(e, PortError::SecondWriter { .. }), "{e:?}");
        let text = e.to_string();
        assert!(
            text.contains(&format!("`{name}/command` already has its writer")),
            "{text}"
        );
        // Readers are welcome beside the writer.
        let _reader = second.receiver::<Command>(Topic::Command).unwrap();
    }
    remove_instance_leftovers(&name).unwrap();
}

#[test]
fn a_service_made_with_room_for_more_writers_is_refused() {
    let name = instance("foreign");
    {
        let other_program = Ipc::new(&name, "other").unwrap();
        let _squat = other_program
            .sender_admitting_writers::<Command>(Topic::Command, 4)
            .unwrap();
        let ours = Ipc::new(&name, "plant").unwrap();
        let e = ours.receiver::<Command>(Topic::Command).err().unwrap();
        let text = e.to_string();
        assert!(matches!(e, PortError::ForeignService { .. }), "{e:?}");
        assert!(
            text.contains("admits 4 publishers where the loop allows 1"),
            "{text}"
        );
        assert!(
            text.contains(&format!("skyloop cleanup --instance {name}")),
            "{text}"
        );
    }
    remove_instance_leftovers(&name).unwrap();
}

#[test]
fn a_receiver_follows_one_writer_and_drops_the_others_samples() {
    let name = instance("follow");
    {
        let node = Ipc::new(&name, "test").unwrap();
        let receiver = node
            .receiver_admitting_writers::<Command>(Topic::Command, 2)
            .unwrap();
        let a = node
            .sender_admitting_writers::<Command>(Topic::Command, 2)
            .unwrap();
        let b = node
            .sender_admitting_writers::<Command>(Topic::Command, 2)
            .unwrap();
        a.send(command(1)).unwrap();
        b.send(command(901)).unwrap();
        b.send(command(902)).unwrap();
        a.send(command(2)).unwrap();
        let mut ticks = Vec::new();
        while let Some(c) = receiver.try_receive().unwrap() {
            ticks.push(c.header.tick);
        }
        assert_eq!(ticks, vec![1, 2], "only the followed writer's samples");
        assert_eq!(receiver.foreign(), 2);
        assert_eq!(receiver.writer_changes(), 0);
        // The followed writer goes (a restarted process): its successor is followed.
        drop(a);
        b.send(command(903)).unwrap();
        assert_eq!(receiver.try_receive().unwrap().unwrap().header.tick, 903);
        assert_eq!(receiver.writer_changes(), 1);
        assert_eq!(receiver.foreign(), 2);
    }
    remove_instance_leftovers(&name).unwrap();
}
