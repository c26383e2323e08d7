//! The control mailbox: requests from the control thread to the loop and its replies, over
//! wait-free SPSC rings, and how the loop answers them (mode changes, e-stop, recording).

use bilateral::{Method, Mode};
use recorder::{EventKind, EventRecord, Record, RecordSink};
use rtrb::{Consumer, Producer, RingBuffer};

use super::RtLoop;
use crate::config::ModeName;
use ipc::{ControlError, LoopStatus};

/// A request from the control thread.
pub enum LoopRequest {
    /// Status only.
    Status,
    /// Change mode.
    SetMode(ModeName, Method),
    /// Latch the emergency stop.
    EStop,
    /// Clear the emergency stop (devices hold).
    ResetEstop,
    /// Start recording into this sink; `detail` becomes the `recording` event.
    Attach {
        /// The recorder's producer end.
        sink: RecordSink,
        /// Event text (formatted off the loop thread).
        detail: String,
    },
    /// Stop recording: the sink comes back in the reply.
    Detach,
}

/// The loop's answer to one [`LoopRequest`].
pub struct LoopReply {
    /// Outcome.
    pub error: ControlError,
    /// Status after handling the request.
    pub status: LoopStatus,
    /// The detached sink (`Detach`), or a sink refused by `Attach`.
    pub sink: Option<RecordSink>,
}

/// The loop's end of the control mailbox.
pub struct Mailbox {
    requests: Consumer<LoopRequest>,
    replies: Producer<LoopReply>,
}

/// The control thread's end.
pub struct MailboxClient {
    /// Requests to the loop.
    pub requests: Producer<LoopRequest>,
    /// Replies, one per request, in order.
    pub replies: Consumer<LoopReply>,
}

/// A mailbox pair.
pub fn mailbox() -> (Mailbox, MailboxClient) {
    let (req_p, req_c) = RingBuffer::new(8);
    let (rep_p, rep_c) = RingBuffer::new(8);
    (Mailbox { requests: req_c, replies: rep_p }, MailboxClient { requests: req_p, replies: rep_c })
}

fn mode_text(mode: ModeName, method: Method) -> (&'static str, &'static str) {
    (mode.name(), if mode == ModeName::Autonomous { method.name() } else { "" })
}

impl RtLoop {
    pub(super) fn handle_mailbox(&mut self, t_ns: u64) {
        let Some(mut mb) = self.mailbox.take() else { return };
        while let Ok(request) = mb.requests.pop() {
            let mut sink_back = None;
            let error = match request {
                LoopRequest::Status => ControlError::None,
                LoopRequest::SetMode(mode, method) => self.set_mode(t_ns, mode, method),
                LoopRequest::EStop => {
                    if !self.estop {
                        self.estop = true;
                        self.switch_controller(Mode::SafeStop);
                        self.event(
                            t_ns,
                            EventKind::SafeStop,
                            format_args!("emergency stop latched"),
                        );
                    }
                    ControlError::None
                }
                LoopRequest::ResetEstop => {
                    if self.estop {
                        self.estop = false;
                        self.selected = ModeName::Hold;
                        self.arbiter.end_episode();
                        self.switch_controller(Mode::Hold);
                        self.event(
                            t_ns,
                            EventKind::Hold,
                            format_args!("emergency stop reset: both devices hold"),
                        );
                    }
                    ControlError::None
                }
                LoopRequest::Attach { sink, detail } => {
                    if self.sink.is_some() {
                        sink_back = Some(sink);
                        ControlError::AlreadyRecording
                    } else {
                        self.sink = Some(sink);
                        self.push(Record::Event(EventRecord {
                            t_ns,
                            kind: EventKind::Recording,
                            detail,
                        }));
                        ControlError::None
                    }
                }
                LoopRequest::Detach => {
                    if self.sink.is_some() {
                        self.event(t_ns, EventKind::Recording, format_args!("recording stopped"));
                        sink_back = self.sink.take();
                        ControlError::None
                    } else {
                        ControlError::NotRecording
                    }
                }
            };
            let status = self.status();
            if mb.replies.push(LoopReply { error, status, sink: sink_back }).is_err() {
                // The control thread always drains replies; a full ring means it is gone.
            }
        }
        self.mailbox = Some(mb);
    }

    pub(super) fn set_mode(&mut self, t_ns: u64, mode: ModeName, method: Method) -> ControlError {
        if self.estop {
            return ControlError::EstopLatched;
        }
        let (from, from_m) = mode_text(self.selected, self.method);
        let (to, to_m) = mode_text(mode, method);
        self.selected = mode;
        self.method = method;
        self.switch_controller(mode.to_mode(method));
        if mode == ModeName::Autonomous {
            self.arbiter.new_episode(t_ns);
        } else {
            self.arbiter.end_episode();
        }
        let episode = self.arbiter.episode();
        self.event(
            t_ns,
            EventKind::Phase,
            format_args!("mode {from} {from_m} -> {to} {to_m} (episode {episode})"),
        );
        ControlError::None
    }
}
