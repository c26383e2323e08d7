//! Minimal policy client: answers every state frame with a command. Without `--target` it
//! holds the slave where it is (θcmd = θs, θ̇cmd = 0, τcmd = 0); with `--target θ1,θ2,θ3` it
//! commands that pose. Every received state is answered, oldest first. `cargo run -p daemon --example client -- [--prefix bilate/] [--target ..]`
use std::time::Duration;

use bilateral::CommandFrame;
use ipc::PolicyClient;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1));
    let prefix = arg("--prefix").map_or("bilate/", |s| s.as_str());
    let target: Option<Vec<f64>> = match arg("--target") {
        Some(t) => Some(t.split(',').map(str::parse).collect::<Result<_, _>>()?),
        None => None,
    };
    let client = PolicyClient::open(prefix, Duration::from_secs(10))?;
    eprintln!("client: connected to {prefix}state / {prefix}command");
    let mut answered = 0u64;
    loop {
        let Some(state) = client.next_state() else {
            std::thread::sleep(Duration::from_micros(100));
            continue;
        };
        let mut cmd = [0.0; 9];
        match &target {
            Some(t) => cmd[..3].copy_from_slice(&t[..3]),
            None => cmd[..3].copy_from_slice(&state.slave[..3]),
        }
        let frame = CommandFrame {
            seq: state.seq,
            time_ns: state.time_ns,
            episode: state.episode,
            dims: 9,
            cmd,
        };
        if client.send(&frame) {
            answered += 1;
            if answered % 500 == 0 {
                eprintln!("client: answered {answered} states (last seq {})", state.seq);
            }
        }
    }
}
