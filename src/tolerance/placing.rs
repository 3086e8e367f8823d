//! Measuring the mesh, reading the input, and the grid: its frame and the classification of its
//! cells.

/// Measuring the mesh: quality, fidelity to the input, capture of CAD features, and the bars the
/// summary reads against.
#[derive(Debug, Clone, Copy)]
pub struct Measure {
    /// Verdict's `VERDICT_DBL_MIN`: a Jacobian column with squared length at or below this is a
    /// degenerate (collapsed) edge, and the hex counts as degenerate, not as perfect.
    pub degenerate_length_sq: f64,
    /// A hex with a scaled Jacobian at most this is flat (a corner's edges coplanar, as where three
    /// nodes of a boundary quad lie on one straight curve: zero up to round-off, of either sign
    /// once the mesh is rotated back); smoothing untangles it like an inverted one, and the summary
    /// counts it.
    pub flat_sj: f64,
    /// Quality summary threshold for "poor" hexes, as in the project's bar.
    pub poor_sj: f64,
    /// The project's bar for the minimum scaled Jacobian of CAD parts (counted in the summary, and
    /// the green verdict of the quality page).
    pub bar_sj: f64,
    /// A CAD curve point or corner is captured when a mesh edge or node is within this fraction of
    /// `h` (the bar's measure); curves are sampled at the same spacing.
    pub capture_rel_h: f64,
    /// A hex with an edge shorter than this fraction of `h` is a sliver, counted in the quality
    /// report: sound by its scaled Jacobian, but a tiny stable time step and a stiff corner to a
    /// solver.
    pub sliver_edge_rel_h: f64,
    /// The run warns when its Hausdorff distance to the input exceeds this many cells: a feature
    /// thinner than the cells (a cusp, a slot, a hole that closed) was not resolved.
    pub fidelity_warn_rel_h: f64,
    /// The input surface's distance to the mesh is read at points this many cells apart at most
    /// (`fidelity::surface_samples`): along its triangles' edges and, on curved patches, across
    /// them. Read only at vertices, edge midpoints and centroids, a long thin triangle (a
    /// round wall in a few long facets) is read at a few points along its length, and the farthest
    /// point of the mesh is missed; a third of a cell puts several samples on every boundary quad.
    /// Evidence: fixtures (docs/tolerances.md).
    pub surface_sample_step_rel_h: f64,
    /// Distinct nodes closer than this fraction of the mesh's diagonal coincide: far below any node
    /// spacing, far above round-off.
    pub coincident_rel_diag: f64,
    /// Hanging nodes: a node within this fraction of a boundary edge's length of the edge, and that
    /// far from its ends, lies on it.
    pub hanging_rel_edge: f64,
}

pub const MEASURE: Measure = Measure {
    degenerate_length_sq: 1.0e-30,
    flat_sj: 1.0e-6,
    poor_sj: 0.2,
    bar_sj: 0.3,
    capture_rel_h: 0.1,
    sliver_edge_rel_h: 0.01,
    fidelity_warn_rel_h: 1.0,
    surface_sample_step_rel_h: 0.33,
    coincident_rel_diag: 1.0e-9,
    hanging_rel_edge: 1.0e-6,
};

/// Reading the input: welding its vertices, and the CAD features (patches, curves, corners, tight
/// turns and folds) read from its triangles.
#[derive(Debug, Clone, Copy)]
pub struct Input {
    /// Vertices closer than this fraction of the input's bounding-box diagonal are one vertex. CAD
    /// exporters write binary STL in f32 and compute shared corners separately, so copies of one
    /// corner differ by a few f32 ulps (about 1e-7 relative); 1e-5 of the diagonal welds those and
    /// jitter of 1e-6, and is still far below any real feature (10 µm on a 1 m part).
    pub weld_rel_diag: f64,
    /// Default feature angle, degrees: an edge is sharp when its two triangles' normals differ by
    /// more than this. CAD exporters tessellate fillets and cylinders with steps of a few degrees
    /// to about 20 (a quarter-round fillet in four or more facets), which stay smooth; machined
    /// edges are 90 degrees or close to it, and chamfers 45. 30 degrees splits the two groups with
    /// room on both sides.
    pub feature_angle_deg: f64,
    /// A patch is planar when every vertex lies within this fraction of the diagonal of its
    /// best-fit plane: a few f32 round-offs of a CAD export (same reason as the weld tolerance).
    pub planar_rel_diag: f64,
    /// A planar patch's area vectors add up to at least this fraction of its area (all normals
    /// within about 0.8 degrees of each other on average); symmetric curved patches add up to much
    /// less.
    pub planar_normal_cos: f64,
    /// A curve is straight when every vertex lies within this fraction of the diagonal of the
    /// segment between its ends.
    pub straight_rel_diag: f64,
    /// Tight turns of convex curves made corners (`FeatureModel::with_tight_turns`): the turn is
    /// read between the chords reaching this many cells along the curve either side of a vertex, so
    /// that a rounded tip narrower than a cell reads as one turn and gets a corner, while the small
    /// steps of a tessellated arc do not. Evidence: fixtures (docs/tolerances.md).
    pub turn_window_rel_h: f64,
    /// The model with the tight turns of re-entrant curves too (kept where the chains allow, turn
    /// by turn) reads every turn between the chords reaching this many cells either side: a little
    /// wider than [`Input::turn_window_rel_h`], so that a re-entrant rounded tip of about 0.4
    /// cells' radius turns by more than the feature angle and gets its corner; much wider reads
    /// turns that are not tips. Evidence: fixtures (docs/tolerances.md).
    pub reentrant_turn_window_rel_h: f64,
    /// Tight folds made curves (`FeatureModel::with_tight_folds`): the turns at their ends are read
    /// between chords reaching this many cells along the curves (tighter than a tip made a corner).
    pub fold_window_rel_h: f64,
    /// Tight folds: the two tight turns a fold joins are at most this many cells apart (a rounded
    /// edge far narrower than a cell between them, a few cells long). Evidence: fixtures
    /// (docs/tolerances.md).
    pub fold_max_rel_h: f64,
    /// Tight folds: the path of surface edges between the two turns is at most this many times as
    /// long as the distance between them (it runs straight along the fold).
    pub fold_straight: f64,
    /// Tight folds: the axis each of the two curves turns about at its tight turn lies within this
    /// many degrees of the fold (a rounded edge extruded along the fold, crossed by the two
    /// curves).
    pub fold_axis_deg: f64,
}

pub const INPUT: Input = Input {
    weld_rel_diag: 1.0e-5,
    feature_angle_deg: 30.0,
    planar_rel_diag: 1.0e-5,
    planar_normal_cos: 0.9999,
    straight_rel_diag: 1.0e-5,
    turn_window_rel_h: 0.25,
    reentrant_turn_window_rel_h: 0.3,
    fold_window_rel_h: 0.1,
    fold_max_rel_h: 8.0,
    fold_straight: 1.05,
    fold_axis_deg: 20.0,
};

/// The grid: its cell size, its orientation, the planes it puts through faces and the columns
/// through round holes.
#[derive(Debug, Clone, Copy)]
pub struct Frame {
    /// Default target hex count when neither `--size` nor `--cells` is given: about what an analyst
    /// runs a first linear-static check on, and what the quality bar of the project is stated at.
    pub default_target_hexes: usize,
    /// Cell-size search: relative precision of the bisection on `h` for a target hex count.
    pub size_search_rel: f64,
    /// Bounds of the cell-size search, in units of the cube root of the volume.
    pub size_search_bounds: (f64, f64),
    /// Estimated peak bytes per hex of a whole run (measured by the benchmark: well under this).
    /// Used to refuse runs that would not fit in memory before allocating them.
    pub bytes_per_hex_estimate: f64,
    /// Largest node count addressable by the u32 node ids of [`crate::hex::HexMesh`].
    pub max_nodes: u64,
    /// A part must be at least this many cells thick across its thinnest extent (in the grid's
    /// frame): with fewer, the layers from its two sides meet and the hexes between them cannot be
    /// valid.
    pub min_cells_across: f64,
    /// A planar patch is aligned with a grid axis when its normal is within this angle (degrees) of
    /// it. CAD faces meant to be parallel are so to f32 round-off; a degree catches them all and is
    /// still far from any intentional draft angle worth resolving with a rotated grid.
    pub align_angle_deg: f64,
    /// Grid planes placed through aligned planar faces closer than this fraction of `h` to each
    /// other are merged (the larger face keeps its plane), so that no cell is thinner than this.
    pub min_cell_rel_h: f64,
    /// Candidate grid frames are built from pairs among this many largest planar patches.
    pub candidate_patches: usize,
    /// The oriented bounding box is computed on at most this many vertices (every k-th one of the
    /// canonical order): CGAL's optimisation costs seconds on 100k points, and a few thousand give
    /// a box within a fraction of a percent of the full one.
    pub obb_max_points: usize,
    /// Relative round-off: two areas, extents or scores this close (relative) are equal, so that a
    /// rotated copy of a part makes the same choices as the part.
    pub round_off_rel: f64,
    /// Vectors whose normalised dot product is below this are orthogonal (the edges of CGAL's
    /// oriented box, which it computes in floating point).
    pub orthogonal_cos: f64,
    /// A closed CAD curve is a circle for the grid's columns (`grid::orient`) if its vertices lie
    /// within this fraction of its radius of a circle across a frame axis.
    pub circle_round_rel_r: f64,
    /// Fewer vertices than this do not tell a circle from a polygon: such a loop gets no column.
    pub circle_min_vertices: usize,
    /// Circles of radius up to this many cells get a column of cells through them. A grid of cells
    /// no wider than about one cell always has one inside a circle of radius sqrt(2) cells; up to
    /// this radius the column also sets how many nodes go round the rim (see `grid::orient`): a
    /// column of three by three gives twelve evenly spread, where the staircase gives eight
    /// irregular ones. Larger circles get columns of more cells ([`Frame::circle_even_max_rel_h`]).
    /// Evidence: fixtures (docs/tolerances.md).
    pub circle_column_max_rel_h: f64,
    /// Circles of radius up to this many cells, larger than [`Frame::circle_column_max_rel_h`], get
    /// a column too, of the fewest cells across that keep the chords between its 4k boundary nodes,
    /// evenly spread, within [`Frame::circle_column_sag_rel_diag`] of the diagonal, its cells at
    /// most one wide and at least [`Frame::circle_column_min_cell_rel_h`]. Such a hole stays open
    /// without, but the staircase of the cells round it spreads its boundary nodes unevenly (quads
    /// of three times the arc of their neighbours), and the widest of them stray from the wall; the
    /// same holds for bosses. Evidence: fixtures (docs/tolerances.md).
    pub circle_even_max_rel_h: f64,
    /// Half the width of that column, as a fraction of the circle's radius: its cells' corners lie
    /// at 0.85 of the radius from the centre, inside the circle.
    pub circle_column_half_rel_r: f64,
    /// A column's cells are at least this many cells wide: across smaller holes (radius under 0.83
    /// cells) the pillow and the chains have too little room and left hexes inverted; such a hole
    /// is closed and the run says so.
    pub circle_column_min_cell_rel_h: f64,
    /// ... but a column of up to three by three cells may have cells down to this many cells wide,
    /// if that brings the chords round its circle within [`Frame::circle_column_sag_rel_diag`] of
    /// the diagonal (evenly spread; smoothing spreads them up to half as far again): a hole of
    /// about one cell's radius gets twelve rim nodes instead of eight. Evidence: fixtures
    /// (docs/tolerances.md).
    pub circle_column_min_fine_cell_rel_h: f64,
    /// The chords between a column's rim nodes, evenly spread, lie within this share of the
    /// diagonal of its circle: half the Hausdorff distance the mesh aims at, since smoothing
    /// spreads the nodes up to half as far again.
    pub circle_column_sag_rel_diag: f64,
    /// A column of up to three by three cells gets a fourth where the round loop itself, the
    /// input's polygon, lies farther than this fraction of the diagonal (the Hausdorff distance the
    /// mesh aims at) from the chords of its 12 rim nodes, however they are turned, and no farther
    /// from the 16 of four by four (cells still [`Frame::circle_column_min_fine_cell_rel_h`] wide):
    /// a coarse polygon's corners stand out of the chords of 12 nodes. Measured against the circle
    /// instead of the polygon, more holes got four by four and the meshes came out poorer.
    /// Evidence: fixtures (docs/tolerances.md).
    pub circle_loop_off_rel_diag: f64,
    /// A circle round a column's axis, larger than the column's circle, gets its own planes up to
    /// this many cells of radius.
    pub circle_ring_max_rel_h: f64,
    /// Circular arcs of curves given columns like small holes' (`orient::arcs_of`; a pocket's
    /// rounded corners, a slot's ends): runs of at least this many points of the curve on one
    /// circle,
    pub arc_min_points: usize,
    /// stepping at most this many degrees from point to point,
    pub arc_max_step_deg: f64,
    /// the largest step at most this many times the smallest (a tessellated arc steps evenly; a
    /// straight run beside it fits a wide circle too),
    pub arc_step_spread: f64,
    /// and turning through at least this many degrees: a pocket's rounded corner turns 90, a slot's
    /// end 180; a gentle bend of a curve is not a hole's rim. Evidence: fixtures
    /// (docs/tolerances.md).
    pub arc_min_turn_deg: f64,
    /// A size chosen for a hex count is raised this many times at most for the planes of the
    /// columns along circular arcs (each round counts the hexes the grid would give at the new
    /// size).
    pub arc_size_rounds: usize,
    /// A flat part of a curved patch (a face blended into its neighbours by tangent fillets, which
    /// the feature graph joins into one smooth patch with them) gets a grid plane when it spans at
    /// least this many cells in both directions of its plane (see `grid::orient`).
    pub flat_part_min_extent_rel_h: f64,
    /// ... and covers at least this many cells (`h` squared). Planes through large flat parts of
    /// filleted faces lift the minimum there and remove inverted hexes; planes through small ones
    /// (a filleted boss's or pocket's walls, 10 to 40 cells) crowd the grid and lowered it. Facet
    /// strips of a tessellated round face along the frame's axes can pass; on such a part the
    /// minimum is unchanged. Evidence: fixtures (docs/tolerances.md).
    pub flat_part_min_area_rel_h2: f64,
}

pub const FRAME: Frame = Frame {
    default_target_hexes: 50_000,
    size_search_rel: 1.0e-3,
    size_search_bounds: (1.0e-6, 1.0e3),
    bytes_per_hex_estimate: 600.0,
    max_nodes: u32::MAX as u64 - 1,
    min_cells_across: 2.0,
    align_angle_deg: 1.0,
    min_cell_rel_h: 0.4,
    candidate_patches: 16,
    obb_max_points: 2000,
    round_off_rel: 1.0e-9,
    orthogonal_cos: 1.0e-6,
    circle_round_rel_r: 0.02,
    circle_min_vertices: 6,
    circle_column_max_rel_h: 3.0,
    circle_even_max_rel_h: 5.0,
    circle_column_half_rel_r: 0.6,
    circle_column_min_cell_rel_h: 0.5,
    circle_column_min_fine_cell_rel_h: 0.4,
    circle_column_sag_rel_diag: 5.0e-4,
    circle_loop_off_rel_diag: 1.0e-3,
    circle_ring_max_rel_h: 2.5,
    arc_min_points: 4,
    arc_max_step_deg: 45.0,
    arc_step_spread: 2.0,
    arc_min_turn_deg: 60.0,
    arc_size_rounds: 3,
    flat_part_min_extent_rel_h: 1.0,
    flat_part_min_area_rel_h2: 50.0,
};

/// Classifying the grid: which cells touch the solid, and the slots narrower than a cell that are
/// opened.
#[derive(Debug, Clone, Copy)]
pub struct Classify {
    /// Fraction of `h` by which a grid cell is grown before the triangle/cell overlap test that
    /// decides "touches the solid". The overlap test is the one floating-point decision of the
    /// sculpting rule; growing the cell makes it conservative (a cell that touches is never
    /// dropped; a cell within 1e-9 h of the surface may be kept, which is harmless).
    pub touch_margin_rel_h: f64,
    /// Slots narrower than the cells: a kept cell whose centre is outside the solid is dropped
    /// when, along exactly one axis, a grid line through one of its edges leaves the solid and
    /// comes back within this many nodes beyond the cell on either side
    /// (`grid::classify::open_slots`). The "touches the solid" rule fills such a gap: a pocket
    /// ending in a cusp had its last cells filled, a cell and more off the surface; gear-like tooth
    /// roots likewise. Asking every line through the cell's edges to come back left the cusp
    /// filled. Evidence: fixtures (docs/tolerances.md).
    pub slot_reach_nodes: usize,
    /// Cells within this many cells of a round CAD loop, across its axis, are not taken for slots:
    /// a grid line near a hole's wall crosses the hole along a chord shorter than the reach, and
    /// small holes have their column of cells (`grid::orient`). Without it wide holes lost cells
    /// along their walls and strayed farther from the surface. Evidence: fixtures
    /// (docs/tolerances.md).
    pub slot_circle_margin_rel_h: f64,
    /// Sub-blocks: the grid is cut into blocks of this many cells a side; blocks that neither meet
    /// a triangle's bounding box nor lie inside the solid are skipped without classifying their
    /// nodes.
    pub block_cells: usize,
}

pub const CLASSIFY: Classify =
    Classify { touch_margin_rel_h: 1.0e-9, slot_reach_nodes: 2, slot_circle_margin_rel_h: 2.0, block_cells: 4 };
