//! The rig: serial protocols of the arm/trigger controller and the laser
//! profiler, drivers written against `Read + Write`, an emulated rig on
//! pseudo-terminals, and the recorder that turns both streams into a
//! session, rotation by rotation.
//!
//! | module | job |
//! | --- | --- |
//! | [`frame`] | COBS framing with CRC-16, resynchronising decoder |
//! | [`protocol`] | the messages of both devices, byte by byte |
//! | [`device`] | commands with replies and timeouts, data frames |
//! | [`driver`] | the instrument interface the recorder uses, and the protocol's driver |
//! | [`clock`] | unwrapping device counters, fitting them to host time |
//! | [`calibration`] | counts to angles, heights and track positions |
//! | [`bed`] | the synthetic washboard the emulator measures |
//! | [`emulator`] | both devices on pseudo-terminals, with faults |
//! | [`recorder`] | ports to rotations to session |
//! | [`ports`] | the machine's serial ports, for finding the devices |

pub mod bed;
pub mod calibration;
pub mod clock;
pub mod device;
pub mod driver;
pub mod emulator;
pub mod frame;
pub mod ports;
pub mod protocol;
pub mod recorder;
