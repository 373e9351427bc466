//! `--ball` and `--plane`: where the contacts of the ball and plane methods
//! are made (`plan` plans contacts there, `simulate` makes them there).

use clap::Args;
use etalon::methods::Method;
use etalon::nalgebra::Vector3;
use etalon::plan::Site;

use crate::values::Length;
use crate::{Failure, Result};

/// The sites of the constrained methods, labelled 1, 2, ... in the order
/// given.
#[derive(Args, Clone, Debug, Default)]
pub(crate) struct SiteArgs {
    /// A ball joint's centre in the robot's world frame (method ball;
    /// repeat for each ball), e.g. `0.5,0,0.3` (bare: the length unit) or
    /// `500mm,0mm,300mm`.
    #[arg(long = "ball", value_name = "X,Y,Z")]
    balls: Vec<String>,
    /// A plane (method plane; repeat for each): a point of it and its normal,
    /// in the robot's world frame, e.g. `0.5,0,0.1,0,0,1`.
    #[arg(long = "plane", value_name = "X,Y,Z,NX,NY,NZ")]
    planes: Vec<String>,
    /// Half the side of the square patch of each plane that is touched
    /// (e.g. `100mm`; bare: the length unit); default 100 mm.
    #[arg(long, value_name = "LENGTH")]
    patch: Option<Length>,
}

/// The `count` comma-separated parts of `text`, the value of `option`.
fn numbers<'a>(option: &str, text: &'a str, count: usize) -> Result<Vec<&'a str>> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != count {
        return Err(Failure::Input(format!(
            "{option} {text}: takes {count} comma-separated values, not {}",
            parts.len()
        )));
    }
    Ok(parts)
}

impl SiteArgs {
    /// Whether any site is given.
    pub(crate) fn given(&self) -> bool {
        !self.balls.is_empty() || !self.planes.is_empty()
    }

    /// The sites of `method` in SI (`l`: metres per file length unit);
    /// an error where sites of the other kind (or none of a method without
    /// sites) are given.
    pub(crate) fn sites(&self, method: Method, l: f64) -> Result<Vec<(String, Site)>> {
        let length = |option: &str, v: &str| -> Result<f64> {
            let x: Length = v.parse().map_err(|e| Failure::Input(format!("{option}: {e}")))?;
            let x = x.si(l);
            if !x.is_finite() {
                return Err(Failure::Input(format!("{option}: {v} is not a finite length")));
            }
            Ok(x)
        };
        let point = |option: &str, parts: &[&str]| -> Result<Vector3<f64>> {
            Ok(Vector3::new(
                length(option, parts[0])?,
                length(option, parts[1])?,
                length(option, parts[2])?,
            ))
        };
        match method {
            Method::Ball if self.planes.is_empty() => self
                .balls
                .iter()
                .enumerate()
                .map(|(i, b)| {
                    Ok((
                        (i + 1).to_string(),
                        Site::Ball(point("--ball", &numbers("--ball", b, 3)?)?),
                    ))
                })
                .collect(),
            Method::Plane if self.balls.is_empty() => {
                let half_size = self.patch.map_or(0.1, |v| v.si(l));
                if !(half_size.is_finite() && half_size > 0.0) {
                    return Err(Failure::Input("--patch must be a positive length".into()));
                }
                self.planes
                    .iter()
                    .enumerate()
                    .map(|(i, text)| {
                        let parts = numbers("--plane", text, 6)?;
                        let normal = parts[3..]
                            .iter()
                            .map(|v| v.parse::<f64>())
                            .collect::<std::result::Result<Vec<f64>, _>>()
                            .map_err(|_| {
                                Failure::Input(format!("--plane {text}: the normal is three plain numbers"))
                            })?;
                        let normal = Vector3::new(normal[0], normal[1], normal[2])
                            .try_normalize(1e-12)
                            .ok_or_else(|| Failure::Input(format!("--plane {text}: the normal is zero")))?;
                        Ok((
                            (i + 1).to_string(),
                            Site::Plane {
                                point: point("--plane", &parts)?,
                                normal,
                                half_size,
                            },
                        ))
                    })
                    .collect()
            }
            _ if !self.given() => Ok(Vec::new()),
            m => Err(Failure::Input(format!(
                "{}: method {m} {}",
                if self.balls.is_empty() { "--plane" } else { "--ball" },
                match m {
                    Method::Ball => "takes balls (--ball), not planes",
                    Method::Plane => "takes planes (--plane), not balls",
                    _ => "has no balls or planes",
                }
            ))),
        }
    }
}
