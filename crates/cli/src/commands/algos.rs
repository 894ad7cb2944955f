//! `transfer-bench algos`: the registered algorithms, their config fields with defaults and
//! docs, and their layer names (what transfer patterns select from).

use tb_agents::registry;

/// List the algorithms: config fields (default, doc) and layer names.
#[derive(clap::Args)]
#[command(after_help = "Examples:
  transfer-bench algos
  transfer-bench algos td3
  transfer-bench algos --json
Fields are set in a spec's [agent] (every algorithm) or [agent.NAME] table, or with
`transfer-bench train --set FIELD=VALUE`. Layer names are those of the default config (the
number of `lN` layers follows `hidden`).")]
pub struct Args {
    /// Only these algorithms.
    names: Vec<String>,
    /// Print JSON (name, about, fields with default and doc, layers).
    #[arg(long)]
    json: bool,
}

pub fn run(a: Args) -> anyhow::Result<()> {
    let mut entries = Vec::new();
    for name in &a.names {
        entries.push(registry::find(name)?);
    }
    if entries.is_empty() {
        entries = registry::algorithms();
    }
    let mut out = Vec::new();
    for e in entries {
        let config = e.default_config();
        let defaults = config.to_json();
        let layers = config.layer_names()?;
        let fields: Vec<serde_json::Value> = e
            .fields()
            .iter()
            .map(|(f, doc)| serde_json::json!({"name": f, "default": defaults[f], "doc": doc}))
            .collect();
        out.push(serde_json::json!({
            "name": e.name(), "about": e.about(), "fields": fields, "layers": layers,
        }));
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    for (i, e) in out.iter().enumerate() {
        if i > 0 {
            println!();
        }
        println!("{}: {}", e["name"].as_str().unwrap_or(""), e["about"].as_str().unwrap_or(""));
        println!("  config fields (default: doc):");
        for f in e["fields"].as_array().into_iter().flatten() {
            println!(
                "    {:<20} {:<14} {}",
                f["name"].as_str().unwrap_or(""),
                f["default"].to_string(),
                f["doc"].as_str().unwrap_or("")
            );
        }
        let layers: Vec<&str> =
            e["layers"].as_array().into_iter().flatten().filter_map(|l| l.as_str()).collect();
        println!("  layers: {}", layers.join(", "));
    }
    Ok(())
}
