//! `etalon import` and `etalon export`: a URDF's chain in as a robot file,
//! a calibrated robot file back into the URDF (docs/urdf.md).

use std::path::{Path, PathBuf};

use clap::Args;
use etalon::Model;
use etalon::urdf::{ExportOptions, Urdf, export, import};

use crate::{Result, every_mistake, write};

/// The chain of a URDF.
#[derive(Args)]
pub(crate) struct ChainArgs {
    /// First link of the chain (default: the URDF's root).
    #[arg(long, value_name = "LINK")]
    pub(crate) base: Option<String>,
    /// Last link of the chain (default: the only leaf below the base).
    #[arg(long, value_name = "LINK")]
    pub(crate) tip: Option<String>,
}

#[derive(Args)]
pub(crate) struct ImportArgs {
    /// The URDF (expanded: run xacro first).
    #[arg(long, value_name = "robot.urdf")]
    urdf: PathBuf,
    #[command(flatten)]
    chain: ChainArgs,
    /// The robot file to write.
    #[arg(long, value_name = "robot.yaml")]
    out: PathBuf,
}

#[derive(Args)]
pub(crate) struct ExportArgs {
    /// The calibrated robot file (imported from --urdf, then calibrated).
    #[arg(long, value_name = "calibrated.yaml")]
    robot: PathBuf,
    /// The URDF it was imported from.
    #[arg(long, value_name = "original.urdf")]
    urdf: PathBuf,
    #[command(flatten)]
    chain: ChainArgs,
    /// The URDF to write.
    #[arg(long, value_name = "calibrated.urdf")]
    out: PathBuf,
    /// Add this link as the measurement frame, joined to the base link by a
    /// fixed joint that carries the calibrated base.
    #[arg(long, value_name = "LINK")]
    world_link: Option<String>,
    /// Put the calibrated tool on a new link of this name (default: the fixed
    /// joint into the tip carries it, or a new link `<tip>_tool`).
    #[arg(long, value_name = "LINK")]
    tool_link: Option<String>,
    /// Where gear ratios and coupling go when the calibration has them
    /// (default: calibration.yaml beside --out).
    #[arg(long, value_name = "calibration.yaml")]
    side_file: Option<PathBuf>,
}

pub(crate) fn run_import(a: ImportArgs) -> Result<()> {
    let urdf = Urdf::from_file(&a.urdf)?;
    let imp = import(&urdf, a.chain.base.as_deref(), a.chain.tip.as_deref())?;
    write(&a.out, &imp.yaml)?;
    let names: Vec<&str> = imp.model.joints.iter().filter_map(|j| j.name.as_deref()).collect();
    outln!(
        "etalon: imported {} joints from link `{}` to link `{}` ({}) into {}",
        imp.model.n_readings(),
        imp.base,
        imp.tip,
        names.join(", "),
        a.out.display()
    );
    Ok(())
}

pub(crate) fn run_export(a: ExportArgs) -> Result<()> {
    let urdf = Urdf::from_file(&a.urdf)?;
    let model = Model::from_file(&a.robot).map_err(every_mistake)?;
    let opts = ExportOptions {
        world_link: a.world_link.clone(),
        tool_link: a.tool_link.clone(),
    };
    let out = export(&urdf, &model, a.chain.base.as_deref(), a.chain.tip.as_deref(), &opts)?;
    let side = out.side_file.as_ref().map(|text| {
        let path = a
            .side_file
            .clone()
            .unwrap_or_else(|| a.out.parent().unwrap_or(Path::new("")).join("calibration.yaml"));
        (path, text)
    });
    // The side file first: a URDF is never written without what makes it exact.
    if let Some((path, text)) = &side {
        write(path, text)?;
    }
    write(&a.out, &out.urdf)?;
    outln!(
        "etalon: wrote {} ({} joint origins changed{})",
        a.out.display(),
        out.changed.len(),
        if out.changed.is_empty() {
            String::new()
        } else {
            format!(": {}", out.changed.join(", "))
        }
    );
    for n in &out.notes {
        eprintln!("etalon: note: {n}");
    }
    if let Some((path, _)) = side {
        eprintln!("etalon: note: wrote {}: give it to the joint driver", path.display());
    }
    Ok(())
}
