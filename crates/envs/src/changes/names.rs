//! Names of the elements in a model file, read from the XML text without MuJoCo so that
//! changes can be checked before any MuJoCo call.

use std::collections::BTreeMap;

use super::ElementKind;

/// Element names by kind, in file order.
#[derive(Debug, Clone, Default)]
pub struct ElementNames {
    by_kind: BTreeMap<&'static str, Vec<String>>,
}

const ACTUATOR_TAGS: &[&str] = &[
    "general",
    "motor",
    "position",
    "velocity",
    "intvelocity",
    "damper",
    "cylinder",
    "muscle",
    "adhesion",
];

impl ElementNames {
    /// Reads the names from MJCF text. Unnamed actuators are named by their `joint`.
    pub fn from_xml(xml: &str) -> Result<Self, String> {
        let doc = roxmltree::Document::parse(xml).map_err(|e| e.to_string())?;
        let mut names = Self::default();
        for node in doc.descendants().filter(|n| n.is_element()) {
            let tag = node.tag_name().name();
            let in_actuator =
                node.parent_element().is_some_and(|p| p.tag_name().name() == "actuator");
            let kind = match tag {
                "body" => ElementKind::Body,
                "geom" => ElementKind::Geom,
                "joint" => ElementKind::Joint,
                "site" => ElementKind::Site,
                t if in_actuator && ACTUATOR_TAGS.contains(&t) => ElementKind::Actuator,
                _ => continue,
            };
            // Elements inside <default> are classes, not model elements.
            if node.ancestors().any(|a| a.tag_name().name() == "default") {
                continue;
            }
            let name = node.attribute("name").or(if kind == ElementKind::Actuator {
                node.attribute("joint")
            } else {
                None
            });
            if let Some(name) = name {
                names.by_kind.entry(kind.as_str()).or_default().push(name.to_string());
            }
        }
        Ok(names)
    }

    /// The names of `kind`.
    pub fn of(&self, kind: ElementKind) -> &[String] {
        self.by_kind.get(kind.as_str()).map_or(&[], Vec::as_slice)
    }

    /// Whether `kind` has an element `name`.
    pub fn contains(&self, kind: ElementKind, name: &str) -> bool {
        self.of(kind).iter().any(|n| n == name)
    }
}
