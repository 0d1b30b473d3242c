//! Prints a summary of an observation or navigation file: `cargo run --example explore -- FILE`.
fn main() {
    let Some(p) = std::env::args().nth(1) else {
        eprintln!("usage: explore FILE");
        std::process::exit(2);
    };
    let t0 = std::time::Instant::now();
    match rtkwave_rinex_io::read_obs(&p) {
        Ok(f) => {
            println!("read in {:?}", t0.elapsed());
            let h = &f.header;
            println!(
                "version {} crinex {:?} marker {:?} pos {:?} dhen {:?} interval {:?}",
                h.version,
                h.crinex,
                h.marker_name,
                h.approx_position_m.map(|v| (v.x, v.y, v.z)),
                h.antenna_delta_hen_m,
                h.interval_s
            );
            println!(
                "rx {:?} ant {:?} first {:?} last {:?} ts {:?}",
                h.receiver_type,
                h.antenna_type,
                h.time_of_first_obs.map(|t| t.to_string()),
                h.time_of_last_obs.map(|t| t.to_string()),
                h.time_system
            );
            for t in &h.obs_types {
                println!(
                    "  {:?}: {:?}",
                    t.constellation,
                    t.codes.iter().map(|c| c.map(|c| c.to_string()).unwrap_or("-".into())).collect::<Vec<_>>()
                );
            }
            println!("epochs {} events {} warnings {}", f.epochs.len(), f.events.len(), f.warnings.len());
            for w in f.warnings.iter().take(5) {
                println!("  warning: {w}");
            }
            for e in [f.epochs.first(), f.epochs.last()].into_iter().flatten() {
                println!("{} {:?} clk {:?} nsat {}", e.time, e.flag, e.clock_offset_s, e.sats.len());
                for s in e.sats.iter().take(3) {
                    println!(
                        "  {} {:?}",
                        s.sat,
                        s.signals
                            .iter()
                            .map(|(c, v)| format!("{c}={} {:?} {:?}", v.value, v.lli, v.snr))
                            .collect::<Vec<_>>()
                    );
                }
            }
        }
        Err(rtkwave_rinex_io::RinexIoError::WrongType { .. }) => match rtkwave_rinex_io::read_nav(&p) {
            Ok(n) => {
                println!(
                    "nav read in {:?}: version {} gps eph {} other {} klob {:?} warnings {:?}",
                    t0.elapsed(),
                    n.version,
                    n.ephemerides.len(),
                    n.other_records,
                    n.klobuchar,
                    n.warnings
                );
                if let Some(e) = n.ephemerides.first() {
                    println!("{e:?}");
                }
            }
            Err(e) => println!("ERR {e}"),
        },
        Err(e) => println!("ERR {e}"),
    }
}
