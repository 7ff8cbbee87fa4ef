//! The process's own peak memory, for the records of a solve.

/// The peak resident memory of this process so far, in MiB: Linux's
/// `VmHWM` (the high-water mark of the resident set of this program's
/// address space — unlike `getrusage`'s `ru_maxrss` of a child, it does not
/// include the spawning process's memory from before `exec`). `None` where
/// the platform does not report it.
pub fn peak_resident_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    parse_vm_hwm(&status)
}

/// `VmHWM:   12345 kB` → MiB.
fn parse_vm_hwm(status: &str) -> Option<f64> {
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let mut fields = line["VmHWM:".len()..].split_whitespace();
    let kib: f64 = fields.next()?.parse().ok()?;
    (fields.next() == Some("kB")).then_some(kib / 1024.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_high_water_mark_is_read_in_mib() {
        let s = "Name:\ttrajbench\nVmPeak:\t  20480 kB\nVmHWM:\t    5120 kB\nVmRSS:\t 4096 kB\n";
        assert_eq!(parse_vm_hwm(s), Some(5.0));
        assert_eq!(parse_vm_hwm("VmRSS:\t 4096 kB\n"), None);
        assert_eq!(parse_vm_hwm("VmHWM:\t 4096 MB\n"), None);
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn this_process_reports_a_plausible_peak() {
        let before = peak_resident_mib().unwrap();
        let big = vec![1u8; 64 << 20];
        std::hint::black_box(&big);
        let after = peak_resident_mib().unwrap();
        assert!(before > 0.0 && after >= before + 60.0, "{before} → {after}");
    }
}
