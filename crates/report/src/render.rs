//! Every figure of the report, in the order the report shows them, rendered to PNG and SVG.

use crate::data::ReportData;
use crate::plot::Figure;
use tb_results::ResultsError;

/// A rendered figure.
pub struct RenderedFigure {
    /// The experiment it shows.
    pub experiment: String,
    /// File stem under `plots/`.
    pub name: String,
    /// Caption.
    pub caption: String,
    /// PNG bytes.
    pub png: Vec<u8>,
    /// SVG with outlined text.
    pub svg: String,
    /// The SVG as drawn (text as text, values in `<title>`s), for the HTML page.
    pub svg_raw: String,
}

impl RenderedFigure {
    fn new(
        experiment: &str,
        name: String,
        caption: String,
        fig: &Figure,
    ) -> Result<Self, ResultsError> {
        let (png, svg) = fig.render()?;
        let svg_raw = fig.to_svg();
        Ok(Self { experiment: experiment.into(), name, caption, png, svg, svg_raw })
    }
}

const CURVES: &str = "mean evaluation return across seeds with a 95% interval of the mean; thin dotted lines are stuck or diverged runs.";
const DIAGNOSTICS: &str = "the critic's mean Q over each batch and its loss, mean across seeds per condition, on a signed log scale; a diverging critic shows as Q growing by orders of magnitude, and a diverged run's dotted line ends with x at its last row. Where train.csv records them, the actor's saturation: the share of its actions in tanh's flat region (|a| / max_action > 0.999), its mean |a| / max_action, and the norm of dQ/da at its actions.";
const METRICS: &str = "dot = mean across seeds, bar = 95% Student-t interval of the mean (with two or more seeds); runs stuck before the change, and the threshold metrics against a stuck baseline, are not counted.";
const PROFILE: &str = "for each algorithm, the share of its runs whose final return (mean of the last k evaluations) is above τ, averaged over conditions; a curve above another everywhere dominates it. Runs stuck before the change are not counted.";

/// Every figure of the report: per experiment its curves, training diagnostics, detection
/// figures, transfer metrics and performance profile (those that apply).
pub fn all(data: &ReportData) -> Result<Vec<RenderedFigure>, ResultsError> {
    let summaries = crate::data::summarize(&data.metric_rows());
    let mut out = Vec::new();
    for exp in data.experiments() {
        let fig = |name: &str, caption: String, fig: &Figure| {
            RenderedFigure::new(&exp, format!("{exp}_{name}"), caption, fig)
        };
        let curves = crate::figures::curves_figure(data, &exp);
        out.push(fig("curves", format!("Learning curves of `{exp}`: {CURVES}"), &curves)?);
        if let Some(f) = crate::diagnostics::figure(data, &exp) {
            let caption = format!("Training diagnostics of `{exp}` (train.csv): {DIAGNOSTICS}");
            out.push(fig("diagnostics", caption, &f)?);
        }
        for (name, caption, f) in crate::detection::figures(data, &exp) {
            out.push(RenderedFigure::new(&exp, name, caption, &f)?);
        }
        if let Some(f) = crate::figures::aggregate_figure(data, &summaries, &exp) {
            let caption =
                format!("Transfer metrics of `{exp}` per condition and algorithm: {METRICS}");
            out.push(fig("metrics", caption, &f)?);
        }
        if let Some(f) = crate::profile::figure(data, &exp) {
            let caption =
                format!("Performance profile of `{exp}` (rliable's score distribution): {PROFILE}");
            out.push(fig("profile", caption, &f)?);
        }
    }
    Ok(out)
}
