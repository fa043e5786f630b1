//! Compiles `proto/shearcell/v1/*.proto` with protox (pure Rust, no system `protoc`) and
//! generates the prost types; the binary FileDescriptorSet (with imports) is written to OUT_DIR
//! so the MCAP writer can embed it as the schema of every channel.
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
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
