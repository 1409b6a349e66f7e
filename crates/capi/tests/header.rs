//! The committed header is what cbindgen makes of the Rust: C programs see the library as it is.

#[test]
fn header_is_the_rusts() {
    let dir = env!("CARGO_MANIFEST_DIR");
    let config =
        cbindgen::Config::from_file(format!("{dir}/cbindgen.toml")).expect("cbindgen.toml");
    let mut generated = Vec::new();
    cbindgen::Builder::new()
        .with_crate(dir)
        .with_config(config)
        .generate()
        .expect("the header generates")
        .write(&mut generated);
    let path = format!("{dir}/include/supertwist.h");
    let committed = std::fs::read(&path).unwrap_or_default();
    if committed != generated && std::env::var_os("SUPERTWIST_BLESS").is_some() {
        std::fs::write(&path, &generated).expect("the header is writable");
        return;
    }
    assert!(
        committed == generated,
        "include/supertwist.h is not the header of src/lib.rs: run \
         `SUPERTWIST_BLESS=1 cargo test -p supertwist-capi --test header` and commit it"
    );
}
