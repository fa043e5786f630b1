//! Compiles `proto/shearcell/v1/*.proto` with protox (pure Rust, no system `protoc`) and
//! generates the prost types; the binary FileDescriptorSet (with imports) is written to OUT_DIR
//! so the MCAP writer can embed it as the schema of every channel. Also bakes in the git
//! revision (`GIT_REVISION`), which `sim` and `analyze` print with `--version`.
use std::path::PathBuf;
use std::process::Command;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    git_revision();
    let files = [
        "proto/shearcell/v1/scene.proto",
        "proto/shearcell/v1/frames.proto",
        "proto/shearcell/v1/checkpoint.proto",
        "proto/shearcell/v1/event.proto",
    ];
    for f in &files {
        println!("cargo:rerun-if-changed={f}");
    }
    let fds = protox::Compiler::new(["proto"])?
        .include_imports(true)
        .include_source_info(false)
        .open_files(files)?
        .file_descriptor_set();
    let out = PathBuf::from(std::env::var("OUT_DIR")?);
    let bytes = prost::Message::encode_to_vec(&fds);
    std::fs::write(out.join("shearcell_descriptor.bin"), bytes)?;
    prost_build::Config::new().compile_fds(fds)?;
    Ok(())
}

/// Emits SHEARCELL_GIT_REV: the short revision, `-dirty` when tracked files changed.
fn git_revision() {
    let rev = Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_owned())
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "unknown".into());
    let dirty = Command::new("git")
        .args(["status", "--porcelain", "--untracked-files=no"])
        .output()
        .ok()
        .is_some_and(|o| o.status.success() && !o.stdout.is_empty());
    let rev = if dirty && rev != "unknown" { format!("{rev}-dirty") } else { rev };
    println!("cargo:rustc-env=SHEARCELL_GIT_REV={rev}");
    println!("cargo:rerun-if-changed=../.git/HEAD");
    // Commits move the branch ref; the index is not watched (it changes on every `git add`
    // and would rebuild everything), so `-dirty` reflects the tree at the last rebuild.
    println!("cargo:rerun-if-changed=../.git/refs/heads");
}
