//! The serial ports of this machine, for an operator looking for the rig's
//! two devices (`washboard ports`).

/// One serial port as the operating system lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PortListing {
    /// Device path, e.g. `/dev/ttyUSB0`.
    pub path: String,
    /// `usb`, `pci`, `bluetooth` or `unknown`.
    pub kind: &'static str,
    /// USB vendor and product ids, where the port is a USB adapter.
    pub usb_id: Option<(u16, u16)>,
    /// Manufacturer, product and serial number strings, where known.
    pub manufacturer: Option<String>,
    pub product: Option<String>,
    pub serial_number: Option<String>,
}

impl PortListing {
    /// `/dev/ttyUSB0  usb 0403:6001  FTDI FT232R USB UART  serial A9XYZ`.
    pub fn line(&self) -> String {
        let mut s = format!("{:<22} {:<9}", self.path, self.kind);
        if let Some((vid, pid)) = self.usb_id {
            s.push_str(&format!(" {vid:04x}:{pid:04x}"));
        }
        for part in [&self.manufacturer, &self.product].into_iter().flatten() {
            s.push(' ');
            s.push_str(part);
        }
        if let Some(sn) = &self.serial_number {
            s.push_str(&format!("  serial {sn}"));
        }
        s
    }
}

/// The serial ports the operating system knows (on Linux, from sysfs), in
/// path order.
pub fn list() -> Result<Vec<PortListing>, String> {
    let mut ports: Vec<PortListing> = serialport::available_ports()
        .map_err(|e| format!("listing serial ports: {e}"))?
        .into_iter()
        .map(|p| {
            let mut listing = PortListing {
                path: p.port_name,
                kind: "unknown",
                usb_id: None,
                manufacturer: None,
                product: None,
                serial_number: None,
            };
            match p.port_type {
                serialport::SerialPortType::UsbPort(u) => {
                    listing.kind = "usb";
                    listing.usb_id = Some((u.vid, u.pid));
                    listing.manufacturer = u.manufacturer;
                    listing.product = u.product;
                    listing.serial_number = u.serial_number;
                }
                serialport::SerialPortType::PciPort => listing.kind = "pci",
                serialport::SerialPortType::BluetoothPort => listing.kind = "bluetooth",
                serialport::SerialPortType::Unknown => {}
            }
            listing
        })
        .collect();
    ports.sort_by(|a, b| a.path.cmp(&b.path));
    Ok(ports)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_usb_adapter_reads_with_its_ids_and_names() {
        let p = PortListing {
            path: "/dev/ttyUSB0".into(),
            kind: "usb",
            usb_id: Some((0x0403, 0x6001)),
            manufacturer: Some("FTDI".into()),
            product: Some("FT232R USB UART".into()),
            serial_number: Some("A9XYZ".into()),
        };
        assert_eq!(
            p.line(),
            "/dev/ttyUSB0           usb       0403:6001 FTDI FT232R USB UART  serial A9XYZ"
        );
    }

    #[test]
    fn listing_this_machine_does_not_fail() {
        // Whatever ports the machine has, the listing is sorted and each
        // path is absolute.
        let ports = list().expect("listing");
        assert!(ports.windows(2).all(|w| w[0].path <= w[1].path));
        assert!(ports.iter().all(|p| p.path.starts_with('/')));
    }
}
