//! Sets `arm_fpu` for the Cortex-M targets whose single-precision FPU has a fused
//! multiply-add (`vfma.f32`, FPv4-SP and later): the M4F, M7 and M33. Cortex-R targets with
//! a hard-float ABI are left out: their VFPv3 has no fused multiply-add.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(arm_fpu)");
    println!("cargo::rerun-if-env-changed=TARGET");
    let target = std::env::var("TARGET").unwrap_or_default();
    let m_profile = target.starts_with("thumbv7em-") || target.starts_with("thumbv8m.main-");
    if m_profile && target.ends_with("-eabihf") {
        println!("cargo::rustc-cfg=arm_fpu");
    }
}
