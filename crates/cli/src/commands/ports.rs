//! `washboard ports`: the serial ports of this machine.

use washboard_rig::ports;

/// List this machine's serial ports, with USB vendor and product ids,
/// manufacturer, product and serial number where the adapter reports
/// them, so that an operator can tell the arm controller from the
/// profiler and write their paths into the rig file's [ports] (a
/// `/dev/serial/by-id/...` path stays the same across replugs).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print the list as JSON.
    #[arg(long)]
    json: bool,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let list = ports::list().map_err(anyhow::Error::msg)?;
    if args.json {
        let rows: Vec<serde_json::Value> = list
            .iter()
            .map(|p| {
                serde_json::json!({
                    "path": p.path,
                    "kind": p.kind,
                    "usb_vid": p.usb_id.map(|(v, _)| format!("{v:04x}")),
                    "usb_pid": p.usb_id.map(|(_, q)| format!("{q:04x}")),
                    "manufacturer": p.manufacturer,
                    "product": p.product,
                    "serial_number": p.serial_number,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(());
    }
    if list.is_empty() {
        println!(
            "no serial ports found: is the device plugged in (see `dmesg` for what the kernel \
             saw)? USB adapters appear as /dev/ttyUSB* or /dev/ttyACM*"
        );
        return Ok(());
    }
    for p in &list {
        println!("{}", p.line());
    }
    if std::path::Path::new("/dev/serial/by-id").is_dir() {
        println!("stable names for USB adapters: ls -l /dev/serial/by-id");
    }
    Ok(())
}
