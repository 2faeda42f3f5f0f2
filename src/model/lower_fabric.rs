//! Lowering of reconfigurable regions: the `region` items, the `hw` blocks that load into
//! them (`region NAME`, `bitstream SIZE`) and what a spec with regions must also declare
//! (the platform's `config_port`; each task within its region's fabric).

use super::lower::{Cx, REGION_FIELDS, unknown};
use super::placement::{Resource, fabric_of, region_fabric};
use super::*;
use crate::spec::ast;
use crate::spec::codes;
use crate::spec::{Diagnostic, Span};

impl Cx {
    /// The `region` items, each name once.
    pub(super) fn regions(&mut self, items: &[&ast::Region]) -> Vec<Region> {
        let mut out: Vec<Region> = Vec::new();
        let mut first: std::collections::HashMap<&str, Span> = std::collections::HashMap::new();
        for r in items {
            if let Some(&prev) = first.get(r.name.name.as_str()) {
                self.duplicate("region", &r.name, prev);
                continue;
            }
            first.insert(r.name.name.as_str(), r.name.span);
            self.spans.0.insert(Site::Region(out.len()), r.name.span);
            let mut fabric = Resources::default();
            for f in self.fields(&r.fields, REGION_FIELDS, &format!("region `{}`", r.name.name)) {
                let fig = self.fabric_amount(f);
                match f.key.name.as_str() {
                    "lut" => fabric.lut = fig,
                    "ff" => fabric.ff = fig,
                    "dsp" => fabric.dsp = fig,
                    _ => fabric.bram18 = fig,
                }
            }
            out.push(Region { name: r.name.name.clone(), title: r.title.as_ref().map(|t| t.value.clone()), fabric });
        }
        out
    }

    /// Resolves an `hw` block's `region NAME`; a region needs a `bitstream` and a
    /// `bitstream` a region (static fabric loads nothing).
    pub(super) fn hw_region(&mut self, imp: &mut Implementation, b: &ast::Block, regions: &[Region], what: &str) {
        if let Some((_, name)) = &b.region {
            imp.region = regions.iter().position(|r| r.name == name.name);
            if imp.region.is_none() {
                let names: Vec<&str> = regions.iter().map(|r| r.name.as_str()).collect();
                self.diags.push(
                    unknown("region", name, &names).with_note("a region is declared with `region NAME { lut .. }`"),
                );
            }
        }
        let bitstream = b.fields.iter().find(|f| f.key.name == "bitstream");
        if let Some(f) = b.fields.iter().find(|f| f.key.name == "load_energy").filter(|_| b.region.is_none()) {
            self.error(
                codes::E0173,
                format!("{what} declares a `load_energy` but no `region`"),
                f.span,
                "static fabric loads no bitstream",
            );
        }
        match (&b.region, bitstream) {
            (Some((key, _)), None) => self.error(
                codes::E0106,
                format!("{what} loads into a region but lacks the field `bitstream`"),
                key.span,
                "expected a `bitstream` field (the partial bitstream's size) in this block",
            ),
            (None, Some(f)) => self.error(
                codes::E0173,
                format!("{what} declares a `bitstream` but no `region`"),
                f.span,
                "static fabric loads no bitstream",
            ),
            _ => {}
        }
    }

    /// A spec with regions declares the configuration port, and every task fits its region.
    pub(super) fn check_regions(&mut self, platform: &Platform, items: &[&ast::Task], tasks: &[Task]) {
        if platform.config_port_bps.is_none()
            && let Some(first) = items.iter().find_map(|t| t.hw.as_ref()?.region.as_ref())
        {
            self.diags.push(
                Diagnostic::error(
                    codes::E0173,
                    "a task loads into a region but the platform declares no `config_port`",
                    first.0.span.to(first.1.span),
                    "loaded through the configuration port",
                )
                .with_note("declare the port's bandwidth in `platform`, e.g. `config_port 400 MB/s` (PCAP)"),
            );
        }
        let cap = &platform.capacity;
        for (t, item) in tasks.iter().zip(items) {
            let Some((hw, r)) = t.hw.as_ref().and_then(|hw| Some((hw, platform.regions.get(hw.region?)?))) else {
                continue;
            };
            let (need, has) = (fabric_of(hw, cap), region_fabric(r, cap));
            for res in Resource::ALL {
                if res.of(&need) > res.of(&has) {
                    let span = item
                        .hw
                        .as_ref()
                        .and_then(|b| b.region.as_ref())
                        .map_or(item.name.span, |(k, n)| k.span.to(n.span));
                    self.error(
                        codes::E0174,
                        format!(
                            "`{}` needs {} {} in fabric but region `{}` has {}",
                            t.name,
                            num::show(res.of(&need)),
                            res.name(),
                            r.name,
                            num::show(res.of(&has))
                        ),
                        span,
                        "does not fit its region",
                    );
                }
            }
        }
    }
}
