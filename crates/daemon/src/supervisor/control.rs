//! The control thread's work between loop iterations: opening and closing recordings, the
//! control service's requests, the event-string pool and systemd notifications.

use super::*;

impl Control<'_> {
    pub(super) fn open_recording(
        &mut self,
        path: Option<PathBuf>,
    ) -> Result<(Recording, RecordSink), RunError> {
        let rec = &self.config.recording;
        let path = match path {
            Some(p) => p,
            None => {
                std::fs::create_dir_all(&rec.dir)
                    .map_err(|source| RunError::RecordingDir { path: rec.dir.clone(), source })?;
                let unix_s = std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0, |d| d.as_secs());
                self.file_counter += 1;
                rec.dir.join(format!(
                    "{}-{unix_s}-{}-{}.mcap",
                    rec.file_prefix,
                    std::process::id(),
                    self.file_counter
                ))
            }
        };
        let (recorder, sink) =
            Recorder::start(&path, rec.recorder.clone(), run_metadata(self.config))
                .map_err(|source| RunError::Recorder { path: path.clone(), source })?;
        Ok((Recording { recorder, path }, sink))
    }

    pub(super) fn finish_recording(&mut self) {
        if let Some(Recording { recorder, path }) = self.recording.take() {
            let report = recorder.finish().ok();
            self.closed.push(RecordingReport { path, report });
        }
    }

    /// A recording whose writer failed (disk full, file too large, I/O error) is stopped:
    /// the loop lets go of its sink, the file keeps every chunk completed before the failure
    /// (the recorder salvages it), one `bilated: error:` line names the file and the cause,
    /// and `recording_failures` counts it. The loop never waits on the dead writer.
    pub(super) fn stop_failed_recording(&mut self) {
        let failed =
            self.recording.as_ref().is_some_and(|r| r.recorder.status() == WriterStatus::Failed);
        if !failed {
            return;
        }
        let reply = self.ask(LoopRequest::Detach);
        drop(reply.sink);
        self.finish_recording();
        self.recording_failures += 1;
        if let Some(RecordingReport { path, report: Some(rep) }) = self.closed.last() {
            let cause = rep.failure.as_ref().map(|f| error_chain(f)).unwrap_or_default();
            eprintln!(
                "bilated: error: recording {} stopped: {cause}; every chunk completed before the failure is kept (bilated recover FILE OUT); the loop goes on",
                path.display()
            );
        }
    }

    pub(super) fn loop_alive(&self) -> bool {
        !self.shared.done.load(Ordering::Acquire)
    }

    pub(super) fn drain_replies(&mut self) {
        while let Ok(reply) = self.mailbox.replies.pop() {
            drop(reply.sink);
        }
    }

    /// Sends one request to the loop and waits (bounded) for its reply.
    pub(super) fn ask(&mut self, request: LoopRequest) -> LoopReply {
        let not_responding =
            |status| LoopReply { error: ControlError::LoopNotResponding, status, sink: None };
        if !self.loop_alive() {
            if let LoopRequest::Attach { sink, .. } = request {
                return LoopReply { sink: Some(sink), ..not_responding(self.last_status) };
            }
            return not_responding(self.last_status);
        }
        if let Err(rtrb::PushError::Full(request)) = self.mailbox.requests.push(request) {
            if let LoopRequest::Attach { sink, .. } = request {
                return LoopReply { sink: Some(sink), ..not_responding(self.last_status) };
            }
            return not_responding(self.last_status);
        }
        let start = Instant::now();
        loop {
            match self.mailbox.replies.pop() {
                Ok(reply) if self.stale_replies > 0 => {
                    self.stale_replies -= 1;
                    drop(reply.sink);
                }
                Ok(reply) => {
                    self.last_status = reply.status;
                    return reply;
                }
                Err(_) if start.elapsed() > Duration::from_secs(2) => {
                    self.stale_replies += 1;
                    return not_responding(self.last_status);
                }
                Err(_) => thread::sleep(Duration::from_micros(200)),
            }
        }
    }

    pub(super) fn respond(&mut self, request: &ControlRequest) -> ControlResponse {
        let reply = |error, status, text: &str| ControlResponse::new(error, status, text);
        let Some(kind) = RequestKind::from_code(request.kind) else {
            let r = self.ask(LoopRequest::Status);
            return reply(ControlError::UnknownRequest, r.status, "unknown request kind");
        };
        match kind {
            RequestKind::Status => {
                let r = self.ask(LoopRequest::Status);
                reply(r.error, r.status, "")
            }
            RequestKind::SetMode => {
                let mode = ModeName::from_code(request.arg);
                let method = Method::from_code(request.arg2);
                match (mode, method) {
                    (Some(mode), Some(method)) => {
                        let r = self.ask(LoopRequest::SetMode(mode, method));
                        reply(r.error, r.status, mode.name())
                    }
                    _ => {
                        let r = self.ask(LoopRequest::Status);
                        reply(ControlError::BadArgument, r.status, "bad mode or method code")
                    }
                }
            }
            RequestKind::EStop => {
                let r = self.ask(LoopRequest::EStop);
                reply(r.error, r.status, "emergency stop latched")
            }
            RequestKind::ResetEstop => {
                let r = self.ask(LoopRequest::ResetEstop);
                reply(r.error, r.status, "")
            }
            RequestKind::StartRecording => self.start_recording(request),
            RequestKind::StopRecording => {
                let r = self.ask(LoopRequest::Detach);
                drop(r.sink);
                if r.error != ControlError::None {
                    return reply(r.error, r.status, "not recording");
                }
                self.finish_recording();
                let text = match self.closed.last() {
                    Some(RecordingReport { path, report: Some(rep) }) => {
                        format!(
                            "{}: {} messages, {} dropped",
                            path.display(),
                            rep.summary.messages,
                            rep.dropped_records
                        )
                    }
                    Some(RecordingReport { path, report: None }) => {
                        format!("{}: writer failed", path.display())
                    }
                    None => String::new(),
                };
                reply(ControlError::None, r.status, &text)
            }
        }
    }

    pub(super) fn start_recording(&mut self, request: &ControlRequest) -> ControlResponse {
        if self.recording.is_some() {
            let r = self.ask(LoopRequest::Status);
            return ControlResponse::new(
                ControlError::AlreadyRecording,
                r.status,
                "already recording",
            );
        }
        let path = match request.text() {
            Some("") => None,
            Some(p) => Some(PathBuf::from(p)),
            None => {
                let r = self.ask(LoopRequest::Status);
                return ControlResponse::new(
                    ControlError::BadArgument,
                    r.status,
                    "path is not UTF-8",
                );
            }
        };
        let (recording, sink) = match self.open_recording(path) {
            Ok(x) => x,
            Err(e) => {
                let r = self.ask(LoopRequest::Status);
                return ControlResponse::new(
                    ControlError::RecorderFailed,
                    r.status,
                    &e.to_string(),
                );
            }
        };
        let text = recording.path.display().to_string();
        let detail = format!("recording started: {text}");
        self.recording = Some(recording);
        let r = self.ask(LoopRequest::Attach { sink, detail });
        if r.error != ControlError::None {
            drop(r.sink);
            self.finish_recording();
            return ControlResponse::new(r.error, r.status, "the loop refused the recording");
        }
        ControlResponse::new(ControlError::None, r.status, &text)
    }

    /// Serves control requests and systemd until the loop ends.
    pub(super) fn serve<T>(
        &mut self,
        server: &ControlServer,
        filler: &mut EventPoolFiller,
        handle: &thread::JoinHandle<T>,
    ) {
        let notifier = match Notifier::from_env() {
            Ok(n) => n,
            Err(e) => {
                eprintln!(
                    "bilated: warning: NOTIFY_SOCKET unusable ({e}); no systemd notifications"
                );
                None
            }
        };
        let watchdog = notify::watchdog_interval();
        let mut ready_sent = false;
        let mut last_ping = Instant::now();
        let mut pinged_at_iteration = 0;
        let mut last_sweep = Instant::now();
        while self.loop_alive() && !handle.is_finished() {
            if !ready_sent && self.shared.running.load(Ordering::Acquire) {
                ready_sent = true;
                if let Some(n) = &notifier {
                    let _ = n.send("READY=1\nSTATUS=loop running");
                }
            }
            if let (Some(n), Some(interval)) = (&notifier, watchdog) {
                let iterations = self.shared.iterations.load(Ordering::Acquire);
                if ready_sent
                    && last_ping.elapsed() >= interval / 2
                    && iterations > pinged_at_iteration
                {
                    let _ = n.send("WATCHDOG=1");
                    pinged_at_iteration = iterations;
                    last_ping = Instant::now();
                }
            }
            server.poll(|request| {
                let mut response = self.respond(request);
                response.status.recording_failures = self.recording_failures;
                response
            });
            self.stop_failed_recording();
            filler.refill();
            if last_sweep.elapsed() >= Duration::from_secs(2) {
                ipc::sweep_dead_nodes(server.node());
                access::restrict_shared_memory();
                last_sweep = Instant::now();
            }
            thread::sleep(Duration::from_millis(1));
        }
        if let Some(n) = &notifier {
            let _ = n.send("STOPPING=1");
        }
    }
}
