//! Links the binary against the interpreter pyo3 builds for and makes it find that libpython
//! at run time without `LD_LIBRARY_PATH`: an rpath to the interpreter's `LIBDIR`. Records the
//! interpreter's venv (its `sys.prefix` when that is a venv) as the host's default venv.
//!
//! The interpreter is the one pyo3-build-config picks: `$PYO3_PYTHON`, else
//! `$VIRTUAL_ENV/bin/python`, else `python3` on `PATH` (`make policy-host` sets `PYO3_PYTHON`
//! to the repository's `.venv/bin/python`).
use std::process::Command;

const PROBE: &str = "import sys, sysconfig
print(sysconfig.get_config_var('LIBDIR') or '')
print(sys.prefix if sys.prefix != sys.base_prefix else '')";

fn main() {
    println!("cargo:rerun-if-env-changed=PYO3_PYTHON");
    println!("cargo:rerun-if-env-changed=VIRTUAL_ENV");
    let python = std::env::var("PYO3_PYTHON")
        .ok()
        .or_else(|| std::env::var("VIRTUAL_ENV").ok().map(|v| format!("{v}/bin/python")))
        .unwrap_or_else(|| "python3".to_owned());
    let out = match Command::new(&python).args(["-c", PROBE]).output() {
        Ok(out) if out.status.success() => String::from_utf8_lossy(&out.stdout).into_owned(),
        Ok(out) => panic!(
            "policy_host: {python} failed: {} (set PYO3_PYTHON to the venv's python)",
            String::from_utf8_lossy(&out.stderr).trim()
        ),
        Err(e) => panic!("policy_host: cannot run {python}: {e} (set PYO3_PYTHON)"),
    };
    let mut lines = out.lines();
    let libdir = lines.next().unwrap_or_default().trim();
    let venv = lines.next().unwrap_or_default().trim();
    if !libdir.is_empty() {
        // All targets (bins and tests): each one that runs Python needs to find libpython.
        println!("cargo:rustc-link-arg=-Wl,-rpath,{libdir}");
    }
    println!("cargo:rustc-env=BILATE_BUILD_PYTHON={python}");
    println!("cargo:rustc-env=BILATE_BUILD_LIBDIR={libdir}");
    println!("cargo:rustc-env=BILATE_DEFAULT_VENV={venv}");
}
