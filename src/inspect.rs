//! `hexsculpt inspect`: what hexsculpt sees in an STL file, before meshing it.
use crate::cgal::{box_edges, oriented_bounding_box, CgalError};
use crate::features::{self, FeatureModel};
use crate::io::stl::{StlFormat, TriangleSoup};
use crate::pipeline::{self, FeatureSummary, Size, SurfaceSummary};
use crate::surface::{build_surface, ShellKind, Surface, SurfaceError};
use crate::tolerance;

#[derive(Debug, Clone, serde::Serialize)]
pub struct OrientedBox {
    pub corners: Vec<[f64; 3]>,
    /// Edge lengths, longest first.
    pub extents: [f64; 3],
    pub volume: f64,
}

#[derive(Debug, Clone, serde::Serialize)]
pub struct Inspection {
    pub format: &'static str,
    pub watertight: bool,
    pub surface: SurfaceSummary,
    pub outer_shells: usize,
    pub cavities: usize,
    pub features: FeatureSummary,
    pub feature_model: FeatureModel,
    pub oriented_box: OrientedBox,
    /// Cell size for about [`tolerance::Frame::default_target_hexes`] hexes.
    pub suggested_cell_size: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum InspectError {
    #[error(transparent)]
    Surface(#[from] SurfaceError),
    #[error(transparent)]
    Cgal(#[from] CgalError),
}

fn oriented_box(s: &Surface) -> Result<OrientedBox, CgalError> {
    let c = oriented_bounding_box(&s.vertices)?;
    let mut best = match box_edges(&c) {
        Some(e) => e.map(|v| v.length()),
        None => s.bbox.extent().to_array(),
    };
    best.sort_by(|a, b| b.total_cmp(a));
    Ok(OrientedBox { corners: c.iter().map(|p| p.to_array()).collect(), extents: best, volume: best.iter().product() })
}

pub fn inspect(soup: &TriangleSoup, feature_angle: f64) -> Result<Inspection, InspectError> {
    let solid = build_surface(soup)?;
    let model = features::features(&solid, feature_angle);
    Ok(Inspection {
        format: match soup.format {
            StlFormat::Ascii => "ascii",
            StlFormat::Binary => "binary",
        },
        watertight: true,
        outer_shells: solid.shells.iter().filter(|s| s.kind == ShellKind::Outer).count(),
        cavities: solid.shells.iter().filter(|s| s.kind == ShellKind::Cavity).count(),
        features: FeatureSummary::of(&model),
        oriented_box: oriented_box(&solid)?,
        suggested_cell_size: pipeline::cell_size(&solid, Size::Auto),
        surface: SurfaceSummary::of(&solid, soup.triangles.len()),
        feature_model: model,
    })
}

impl Inspection {
    pub fn text(&self) -> String {
        let s = &self.surface;
        let f = &self.features;
        let mut out = format!(
            "{} triangles ({}), {} after repair, {} vertices; closed and manifold\n",
            s.input_triangles, self.format, s.triangles, s.vertices
        );
        let repairs = s.repairs.lines();
        out +=
            &format!("repairs: {}\n", if repairs.is_empty() { "none needed".to_string() } else { repairs.join(", ") });
        out += &format!("shells: {} ({} bodies, {} cavities)\n", s.shells.len(), self.outer_shells, self.cavities);
        for (i, sh) in s.shells.iter().enumerate() {
            out += &format!(
                "  shell {i}: {:?}, {} triangles, genus {}, volume {:.6}\n",
                sh.kind, sh.triangle_count, sh.genus, sh.volume
            );
        }
        out += &format!("volume {:.6}, area {:.6}, diagonal {:.6}\n", s.volume, s.area, s.diagonal);
        out += &format!(
            "features at {}°: {} sharp edges, {} patches ({} planar), {} curves ({} closed, {} straight), {} corners\n",
            f.feature_angle_deg,
            f.sharp_edges,
            f.patches,
            f.planar_patches,
            f.curves,
            f.closed_curves,
            f.straight_curves,
            f.corners
        );
        out += &format!(
            "bounding box ({:.6}, {:.6}, {:.6}) to ({:.6}, {:.6}, {:.6})\n",
            s.bbox_min[0], s.bbox_min[1], s.bbox_min[2], s.bbox_max[0], s.bbox_max[1], s.bbox_max[2]
        );
        let o = &self.oriented_box;
        out += &format!(
            "oriented box {:.6} x {:.6} x {:.6} (volume {:.6})\n",
            o.extents[0], o.extents[1], o.extents[2], o.volume
        );
        out += &format!(
            "suggested cell size {:.6} (about {} hexes)",
            self.suggested_cell_size,
            tolerance::FRAME.default_target_hexes
        );
        out
    }
}
