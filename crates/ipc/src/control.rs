//! Payloads of the control service (`<prefix>control`, iceoryx2 request-response): one
//! fixed-size `#[repr(C)]` request, one fixed-size response carrying a full status
//! snapshot. Type names `bilate::ControlRequest` / `bilate::ControlResponse`.

use iceoryx2::prelude::ZeroCopySend;

/// What a [`ControlRequest`] asks for (`ControlRequest::kind`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum RequestKind {
    /// Only the status snapshot.
    Status = 1,
    /// Change mode: `arg` = mode code (0 hold, 1 teleop-4ch, 2 teleop-possym, 3 autonomous),
    /// `arg2` = method code for autonomous (0 sm-4ch, 1 ss-4ch, 2 sm-wo-force).
    SetMode = 2,
    /// Latch the emergency stop: safe stop until `ResetEstop`.
    EStop = 3,
    /// Clear a latched emergency stop; the devices hold.
    ResetEstop = 4,
    /// Start recording to `text` (a path; empty: an automatic name in `recording.dir`).
    StartRecording = 5,
    /// Stop recording and close the file.
    StopRecording = 6,
}

impl RequestKind {
    /// From the wire code.
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            1 => Self::Status,
            2 => Self::SetMode,
            3 => Self::EStop,
            4 => Self::ResetEstop,
            5 => Self::StartRecording,
            6 => Self::StopRecording,
            _ => return None,
        })
    }
}

/// Why a request failed (`ControlResponse::error`; 0 = none).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ControlError {
    /// Success.
    None = 0,
    /// `kind` unknown.
    UnknownRequest = 1,
    /// A bad mode/method code or path.
    BadArgument = 2,
    /// The emergency stop is latched: reset it first.
    EstopLatched = 3,
    /// Already recording.
    AlreadyRecording = 4,
    /// Not recording.
    NotRecording = 5,
    /// The recorder could not start (see `text`).
    RecorderFailed = 6,
    /// The loop did not answer in time.
    LoopNotResponding = 7,
}

/// Length of the text fields [bytes].
pub const TEXT_LEN: usize = 256;

/// Client → daemon.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("bilate::ControlRequest")]
pub struct ControlRequest {
    /// A [`RequestKind`] code.
    pub kind: u32,
    /// First argument (mode code).
    pub arg: u32,
    /// Second argument (method code).
    pub arg2: u32,
    /// Length of `text` used [bytes].
    pub text_len: u32,
    /// A path (UTF-8, not NUL-terminated), for `StartRecording`.
    pub text: [u8; TEXT_LEN],
}

impl ControlRequest {
    /// A request without text.
    pub fn new(kind: RequestKind, arg: u32, arg2: u32) -> Self {
        Self { kind: kind as u32, arg, arg2, text_len: 0, text: [0; TEXT_LEN] }
    }

    /// A request with text (truncated to [`TEXT_LEN`] bytes).
    pub fn with_text(kind: RequestKind, text: &str) -> Self {
        let mut r = Self::new(kind, 0, 0);
        r.text_len = write_text(&mut r.text, text);
        r
    }

    /// The text, if valid UTF-8.
    pub fn text(&self) -> Option<&str> {
        std::str::from_utf8(&self.text[..(self.text_len as usize).min(TEXT_LEN)]).ok()
    }
}

/// Copies `s` into `buf`, truncated at a character boundary; returns the length used.
pub fn write_text(buf: &mut [u8; TEXT_LEN], s: &str) -> u32 {
    let mut n = s.len().min(TEXT_LEN);
    while !s.is_char_boundary(n) {
        n -= 1;
    }
    buf[..n].copy_from_slice(&s.as_bytes()[..n]);
    n as u32
}

/// The watchdog's view of the command stream (`LoopStatus::command_state`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum CommandState {
    /// Not in autonomous mode: commands are not used.
    Unused = 0,
    /// A fresh command drives the slave.
    Fresh = 1,
    /// The command is stale: the slave holds.
    Hold = 2,
    /// Silence beyond `safe_stop_after_s`: safe stop.
    SafeStop = 3,
}

/// A snapshot of the loop: mode, counters, timing statistics (whole run) [ns, counts].
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, serde::Serialize)]
#[type_name("bilate::LoopStatus")]
pub struct LoopStatus {
    /// Loop iterations done.
    pub iterations: u64,
    /// Sample time of the last iteration [ns].
    pub time_ns: u64,
    /// `bilateral::Mode::code()` of the controller now (4 = safe stop).
    pub mode: u32,
    /// The selected mode (`ModeName` code: 0 hold, 1 teleop-4ch, 2 teleop-possym, 3 autonomous).
    pub selected_mode: u32,
    /// Autonomous method code.
    pub method: u32,
    /// `StateFrame` flags of the last state.
    pub flags: u32,
    /// [`CommandState`] code.
    pub command_state: u32,
    /// 1 when the emergency stop is latched.
    pub estop: u32,
    /// 1 while recording.
    pub recording: u32,
    /// Current episode.
    pub episode: u32,
    /// State frames published.
    pub states_published: u64,
    /// State frames that could not be published (loan/send failed).
    pub state_publish_failures: u64,
    /// `seq` of the last state frame.
    pub last_state_seq: u64,
    /// Command frames received (valid or not).
    pub commands_received: u64,
    /// Command frames accepted (valid, matching a recent state and the episode).
    pub commands_accepted: u64,
    /// Valid frames replaced by a newer one before use.
    pub commands_superseded: u64,
    /// Frames dropped before the loop saw them: the I/O thread's queue to the loop was full
    /// (a client sending faster than the loop takes `ipc.command_buffer + 2` frames per
    /// period). Frames iceoryx2 overwrote in its own buffer are not counted.
    pub commands_overflowed: u64,
    /// Dropped: NaN/Inf, out of range or wrong dims (`Command::validate`).
    pub dropped_invalid: u64,
    /// Dropped: `seq`/`time_ns` not one of the recent state frames.
    pub dropped_unknown_seq: u64,
    /// Dropped: `seq` not newer than the last accepted command.
    pub dropped_old_seq: u64,
    /// Dropped: wrong episode.
    pub dropped_episode: u64,
    /// `seq` of the last accepted command.
    pub last_command_seq: u64,
    /// Entries into hold because the command went stale.
    pub stale_holds: u64,
    /// Entries into safe stop because of silence.
    pub stale_safe_stops: u64,
    /// Returns to fresh commands after hold or safe stop.
    pub resumes: u64,
    /// Periods with a saturated torque.
    pub saturated_periods: u64,
    /// Periods at (or clamped to) a joint limit.
    pub joint_limit_periods: u64,
    /// Periods with a non-finite sensor reading.
    pub sensor_fault_periods: u64,
    /// Records the recorder queue dropped (this recording).
    pub record_dropped: u64,
    /// Recordings stopped because their writer failed (disk full, file too large, I/O error).
    pub recording_failures: u64,
    /// Events not recorded (string pool empty).
    pub events_dropped: u64,
    /// Iterations whose work overran the next deadline.
    pub overruns: u64,
    /// Wake-up latency p50 / p99 / max [ns].
    pub wakeup_p50_ns: u64,
    /// See `wakeup_p50_ns`.
    pub wakeup_p99_ns: u64,
    /// See `wakeup_p50_ns`.
    pub wakeup_max_ns: u64,
    /// Loop work p50 / p99 / max [ns].
    pub work_p50_ns: u64,
    /// See `work_p50_ns`.
    pub work_p99_ns: u64,
    /// See `work_p50_ns`.
    pub work_max_ns: u64,
    /// Slave angles now [rad].
    pub slave_theta: [f64; 3],
    /// Master angles now [rad].
    pub master_theta: [f64; 3],
}

impl LoopStatus {
    /// All dropped frames.
    pub fn dropped_total(&self) -> u64 {
        self.dropped_invalid
            + self.dropped_unknown_seq
            + self.dropped_old_seq
            + self.dropped_episode
    }
}

/// Daemon → client.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("bilate::ControlResponse")]
pub struct ControlResponse {
    /// 1 on success.
    pub ok: u32,
    /// A [`ControlError`] code.
    pub error: u32,
    /// Length of `text` used.
    pub text_len: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// The status after the request was handled.
    pub status: LoopStatus,
    /// A message (e.g. the recording's path, or why it failed).
    pub text: [u8; TEXT_LEN],
}

impl ControlResponse {
    /// A response.
    pub fn new(error: ControlError, status: LoopStatus, text: &str) -> Self {
        let mut r = Self {
            ok: u32::from(error == ControlError::None),
            error: error as u32,
            text_len: 0,
            reserved: 0,
            status,
            text: [0; TEXT_LEN],
        };
        r.text_len = write_text(&mut r.text, text);
        r
    }

    /// The message.
    pub fn text(&self) -> &str {
        std::str::from_utf8(&self.text[..(self.text_len as usize).min(TEXT_LEN)]).unwrap_or("")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_truncated_at_a_character_boundary() {
        let long = "é".repeat(200); // 400 bytes
        let r = ControlRequest::with_text(RequestKind::StartRecording, &long);
        assert_eq!(r.text_len, 256);
        assert_eq!(r.text().unwrap().chars().count(), 128);
        assert_eq!(RequestKind::from_code(r.kind), Some(RequestKind::StartRecording));
        assert_eq!(RequestKind::from_code(99), None);
    }
}
