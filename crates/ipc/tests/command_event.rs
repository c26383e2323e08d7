//! The `command` event service: the daemon's side creates it under the `command` name, a
//! client's `PolicyClient::send` notifies it once per frame, and a bare publish does not.

use std::time::{Duration, Instant};

use ipc::{CommandFrame, IceoryxPolicyIo, PolicyClient, PolicyIo, PolicyServices};

fn services(prefix: &str) -> PolicyServices {
    PolicyServices { prefix: prefix.to_owned(), max_clients: 8, command_buffer: 4 }
}

/// Receives until a frame comes (the client's publisher connects on first use).
fn receive(io: &mut IceoryxPolicyIo) -> CommandFrame {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        if let Some(f) = io.receive_command() {
            return f;
        }
        assert!(Instant::now() < deadline, "no command frame arrived");
        std::thread::sleep(Duration::from_millis(1));
    }
}

#[test]
fn send_notifies_the_command_event_once_per_frame_and_a_bare_publish_does_not() {
    let prefix = format!("bt-cmd-event-{}/", std::process::id());
    let mut io = IceoryxPolicyIo::open(&services(&prefix), "cmd-event-daemon").unwrap();
    let client = PolicyClient::open(&prefix, Duration::from_secs(10)).unwrap();
    assert_eq!(io.take_command_events(), 0, "nothing sent yet");

    let frame = CommandFrame { seq: 7, time_ns: 70, episode: 1, dims: 9, cmd: [0.5; 9] };
    assert!(client.send(&frame));
    assert_eq!(receive(&mut io), frame);
    assert_eq!(io.take_command_events(), 1, "one notification for one frame");
    assert_eq!(io.take_command_events(), 0, "taken");

    assert!(client.publisher.send_copy(CommandFrame { seq: 8, ..frame }).is_ok());
    assert_eq!(receive(&mut io).seq, 8);
    assert_eq!(io.take_command_events(), 0, "a bare publish notifies nothing");
}

#[test]
fn the_event_listener_descriptor_is_readable_exactly_while_a_notification_is_pending() {
    let prefix = format!("bt-cmd-fd-{}/", std::process::id());
    let io = IceoryxPolicyIo::open(&services(&prefix), "cmd-fd-daemon").unwrap();
    let client = PolicyClient::open(&prefix, Duration::from_secs(10)).unwrap();
    let readable = || {
        let mut fds =
            [libc::pollfd { fd: io.command_event_fd(), events: libc::POLLIN, revents: 0 }];
        // SAFETY: one valid pollfd, timeout 0 (never blocks).
        unsafe { libc::poll(fds.as_mut_ptr(), 1, 0) == 1 && fds[0].revents & libc::POLLIN != 0 }
    };
    assert!(!readable(), "nothing pending");
    assert!(client.send(&CommandFrame { seq: 1, dims: 9, ..CommandFrame::default() }));
    assert!(readable(), "pending after a send");
    assert_eq!(io.take_command_events(), 1);
    assert!(!readable(), "taken");
}
