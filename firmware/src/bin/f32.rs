//! The firmware with the estimator in `f32` (see the crate docs).
#![no_std]
#![no_main]

/// The reset handler: the vector table's second word (`link.x`).
#[no_mangle]
pub extern "C" fn _start() -> ! {
    magswarm_firmware::run::<f32>()
}
