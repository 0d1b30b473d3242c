//! Runs a scenario and writes its files: `cargo run -p rtkwave-sim --example simulate -- SCENARIO.toml OUT_DIR [seed]`
//! (the same call as `rtkwave simulate`).

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (Some(scenario), Some(out)) = (args.get(1), args.get(2)) else {
        return Err("usage: simulate SCENARIO.toml OUT_DIR [seed]".into());
    };
    let seed = args.get(3).map(|s| s.parse()).transpose()?;
    let report = rtkwave_sim::run_simulate(scenario, out, seed)?;
    println!("{report:#?}");
    Ok(())
}
