//! The commands that only read or write files: `validate`, `schema`, `plot`.

use super::args::{PlotArgs, SchemaArgs, ValidateArgs};
use super::{EXIT_BAD_INPUT, EXIT_PASS, bad_input};
use shoal::Scenario;

/// `shoal validate FILES`: each file checked (a scenario, or a vehicle model), every problem
/// printed.
pub fn validate(a: ValidateArgs) -> u8 {
    let mut code = EXIT_PASS;
    for p in &a.scenarios {
        if super::model::is_model_file(p) {
            match shoal::scenario::load_model(p) {
                Ok(m) => println!("{}: ok (vehicle model \"{}\", {})", p.display(), m.name, super::model::kind(&m)),
                Err(e) => {
                    eprintln!("{e}");
                    code = EXIT_BAD_INPUT;
                }
            }
            continue;
        }
        match Scenario::from_file(p) {
            Ok(s) => println!(
                "{}: ok ({} vehicles, {} edges, {} obstacles)",
                p.display(),
                s.vehicles.len(),
                s.graph.edge_count(),
                s.obstacles.len()
            ),
            Err(e) => {
                eprintln!("{e}");
                code = EXIT_BAD_INPUT;
            }
        }
    }
    code
}

/// `shoal schema [--model]`.
pub fn schema(a: SchemaArgs) -> u8 {
    print!("{}", if a.model { shoal::scenario::model_schema_json() } else { shoal::scenario::scenario_schema_json() });
    EXIT_PASS
}

/// `shoal plot RUN_DIR`.
pub fn plot(a: PlotArgs) -> u8 {
    let out = a.out.unwrap_or_else(|| a.run_dir.join("figures"));
    let opts = shoal::plot::Options { formats: a.format.0, size: a.size, dpi: a.dpi };
    match shoal::plot::plot_with(&a.run_dir, &out, &opts) {
        Ok(files) => {
            println!(
                "{} files in {} (the one-page report: {})",
                files.len(),
                out.display(),
                out.join(shoal::plot::REPORT).display()
            );
            EXIT_PASS
        }
        Err(e) => bad_input(e),
    }
}
