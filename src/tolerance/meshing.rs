//! The boundary layer, what each boundary node captures, and the runs again (`--max-hausdorff`,
//! refinement).

/// Capture: which CAD corner, curve or face each sculpted boundary node and quad will go to (chains
/// of edges along curves, regions between them, the paper's rule).
#[derive(Debug, Clone, Copy)]
pub struct Capture {
    /// Capture by chains: a CAD corner closer than this many cells to another one gets no node (and
    /// its curves no chain): the grid cannot resolve the feature between them.
    pub corner_spacing_rel_h: f64,
    /// Curve chains: an edge's cost is its length times `1 + (d / (chain_dist_rel_h h))^2`, with
    /// `d` the distance of its midpoint to the curve, so a chain keeps within a fraction of a cell
    /// of the curve wherever the boundary offers such a path.
    pub chain_dist_rel_h: f64,
    /// Curve chains and corners use boundary nodes within this many cells of the curve or corner
    /// (a sculpted boundary lies within a cell diagonal of the surface).
    pub chain_band_rel_h: f64,
    /// The band a curve's chain is looked for in again, in cells, when none runs within
    /// [`Capture::chain_band_rel_h`]. In a frame across a re-entrant edge the staircase stands off
    /// the edge by up to about two cells (the cells in the notch that touch neither face are
    /// dropped), so a re-entrant edge of a block meshed in axes oblique to it had no chain within
    /// two cells and was left out; within three it is chained. Evidence: fixtures
    /// (docs/tolerances.md).
    pub chain_band_wide_rel_h: f64,
    /// Passes over the curves again when some found no path among the chains before them: each with
    /// the curves left out so far chained first (see `hex::capture::assign`).
    pub chain_reorders: usize,
    /// Curve chains: weight of the mismatch between the normals of the quads beside a chain edge
    /// and those of the patches beside the curve (see `hex::capture::assign`).
    pub chain_normal_weight: f64,
    /// Curve chains: weight of a chain edge's component against the curve's direction.
    pub chain_backward_weight: f64,
    /// Curve chains: weight of the square of `1 - |cos|` of a chain edge's angle with the curve, so
    /// that a chain does not climb across its curve (small for the 45-degree steps of a zigzag).
    pub chain_across_weight: f64,
    /// Curve chains: path costs and node distances are compared in whole units of this fraction of
    /// `h`, so that round-off does not break near-ties differently for a moved part. Coarse enough
    /// for single-precision files: with 1e-6 h, the costs of two symmetric paths differed by more
    /// than a unit in one pose of a part and not in another, and the chains with them. Evidence:
    /// fixtures (docs/tolerances.md).
    pub chain_quantum_rel_h: f64,
    /// Capture: corners, curves and a loop's first vertex are ordered by their position in the
    /// grid's frame in whole units of this fraction of `h`: coarse enough that positions equal on
    /// the part (curves starting on one plane, the two vertices of a circle at its leftmost) stay
    /// equal through a single-precision file of the part moved, so their ties break the same way.
    pub order_quantum_rel_h: f64,
    /// A closed curve shorter than this many cells is not chained: its loop would run around a
    /// single node or quad. A round hole down to the smallest that gets a column of cells (radius
    /// 0.83 cells, `Frame::circle_column_min_cell_rel_h`, 5.2 round) has eight nodes round its
    /// rims.
    pub min_loop_rel_h: f64,
    /// A region that its chains name as one patch, where a curve beside a patch its quads lie
    /// nearest was left out, keeps that patch only if at least this share of its quads lie nearest
    /// it (otherwise a patch inside it lost its curves). Asked of every region, it sent narrow tips
    /// between two chains quad by quad: the staircase between them has as many risers nearer the
    /// flank beyond, and those went past the chain, folding the boundary along the tip's edges. A
    /// half is the least share that is a majority. Evidence: fixtures (docs/tolerances.md).
    pub region_min_share: f64,
    /// A region no chain names takes its most common nearest patch only if that holds this share.
    pub region_unlabelled_share: f64,
    /// The sculpting paper's rule for ambiguous moves (`--capture paper`): a node whose nearest
    /// patch is at least this many cells away counts as "about a cell" away, and looks for another
    /// patch within `Capture::paper_reach_rel_h` cells (the most a node can move, in the paper),
    /// following a neighbour that reaches one within `Capture::paper_neighbour_rel_h` cells.
    pub paper_ambiguous_rel_h: f64,
    /// The cells within which such a node looks for another patch: three, the most a node moves in
    /// the paper.
    pub paper_reach_rel_h: f64,
    /// A node follows a neighbour that reaches another patch within this many cells.
    pub paper_neighbour_rel_h: f64,
}

pub const CAPTURE: Capture = Capture {
    corner_spacing_rel_h: 1.0,
    chain_dist_rel_h: 0.3,
    chain_band_rel_h: 2.0,
    chain_band_wide_rel_h: 3.0,
    chain_reorders: 4,
    chain_normal_weight: 2.0,
    chain_backward_weight: 20.0,
    chain_across_weight: 4.0,
    chain_quantum_rel_h: 1.0e-3,
    order_quantum_rel_h: 1.0e-3,
    min_loop_rel_h: 5.25,
    region_min_share: 0.5,
    region_unlabelled_share: 0.75,
    paper_ambiguous_rel_h: 0.5,
    paper_reach_rel_h: 3.0,
    paper_neighbour_rel_h: 1.0,
};

/// The boundary layer: the pillow and the layer tucked under it, hex collapsing, and the rows along
/// re-entrant curves.
#[derive(Debug, Clone, Copy)]
pub struct Boundary {
    /// Baseline fit: the first interior layer (the sculpted grid's boundary nodes, once a pillow
    /// layer is added outside them) starts this fraction of `h` inside the surface, below its
    /// projection. Half a cell keeps both the pillow hex and the next hex about half a cell thick.
    pub pillow_depth_rel_h: f64,
    /// Largest length, in units of the pillow depth, of a tucked node's offset: the least-squares
    /// offset grows without bound as two faces close into a knife edge; beyond a corner's sqrt(3)
    /// the extra length only pushes nodes through the opposite face.
    pub pillow_max_offset: f64,
    /// Regularisation of the least-squares tuck direction, relative to the normals' sum.
    pub lsq_regularisation: f64,
    /// Pillow fit: a tucked node nearer the surface than this fraction of its depth has gone
    /// through a feature thinner than the layer, and its depth is halved, at most
    /// `Boundary::tuck_halvings` times.
    pub tuck_clearance: f64,
    /// At most this many halvings of a tucked node's depth ([`Boundary::tuck_clearance`]): an
    /// eighth of the depth is as thin as a layer gets.
    pub tuck_halvings: usize,
    /// A side copy at a corner where two split chains meet a re-entrant curve stays free on the
    /// surface while the mesh is untangled and smoothed, then goes onto the curve where no hex
    /// around it falls below this (or below where it already was).
    pub on_curve_keep_sj: f64,
    /// A chain of collapsible edges with an edge whose middle is within this many cells of a sharp
    /// CAD curve, running along it, is not zipped: its hexes are the ones that capture the curve.
    pub collapse_curve_clearance_rel_h: f64,
    /// Rows along re-entrant curves (`--reentrant-rows`): only curves at least this many cells long
    /// get them. Shorter ones (a countersink's rim, under twenty cells round) are too cramped, and
    /// rows there lowered the minimum by a factor of five. Evidence: fixtures (docs/tolerances.md).
    pub reentrant_rows_min_length_rel_h: f64,
    /// A copy of a node in a pillowed set of hexes starts this share of the way from the node
    /// towards the mean centre of the set's hexes at it: half-way leaves the new hexes and those
    /// under them equally thick, and gave a higher minimum than a third of the way. Evidence:
    /// fixtures (docs/tolerances.md).
    pub pillow_set_copy_share: f64,
}

pub const BOUNDARY: Boundary = Boundary {
    pillow_depth_rel_h: 0.5,
    pillow_max_offset: 2.0,
    lsq_regularisation: 1.0e-9,
    tuck_clearance: 0.5,
    tuck_halvings: 3,
    on_curve_keep_sj: 0.3,
    collapse_curve_clearance_rel_h: 0.5,
    reentrant_rows_min_length_rel_h: 25.0,
    pillow_set_copy_share: 0.5,
};

/// The fit: the pillowed boundary relaxed and untangled on the surface before the layer under it is
/// placed.
#[derive(Debug, Clone, Copy)]
pub struct Fit {
    /// A boundary node closer than this (relative to `h`) to its closest surface point is "on" the
    /// surface, and the surface normal of its triangle is used as its outward direction.
    pub on_surface_rel_h: f64,
    /// Jacobi sweeps that relax the pillowed boundary on the surface before the layer under it is
    /// placed (see `hex::fit`).
    pub relax_sweeps: usize,
    /// Untangling of the pillowed boundary on the surface before the layer under it is placed (see
    /// `hex::fit`): the nodes of boundary quads whose worst corner (sine of its angle about the
    /// surface normal) is below [`Fit::untangle_below`] move, for at most this many passes, each
    /// within [`Fit::untangle_reach_rel_h`] of `h` of where it started.
    pub untangle_passes: usize,
    /// The sine of a boundary quad's worst corner below which its nodes are untangled on the
    /// surface: about 17 degrees from flat or folded, the same bar as the hexes' 0.3.
    pub untangle_below: f64,
    /// How far, in cells, such a node may go from where relaxation left it: half a cell keeps it
    /// among its own quads.
    pub untangle_reach_rel_h: f64,
}

pub const FIT: Fit = Fit {
    on_surface_rel_h: 1.0e-6,
    relax_sweeps: 10,
    untangle_passes: 40,
    untangle_below: 0.3,
    untangle_reach_rel_h: 0.5,
};

/// `--max-hausdorff`: the runs with smaller cells until the mesh is near enough.
#[derive(Debug, Clone, Copy)]
pub struct Target {
    /// `--max-hausdorff` (`pipeline::run_within`): at most this many runs in all,
    pub runs: usize,
    /// each with cells the last run's times the square root of the target over its distance, times
    /// this margin: the distance does not fall smoothly with the cells (it rose by 8 % when they
    /// shrank by 30 %), so the next run aims a tenth under the target. Evidence: fixtures
    /// (docs/tolerances.md).
    pub shrink_margin: f64,
    /// and that factor kept within this range: cells at least a tenth smaller, at most half;
    pub shrink_range: (f64, f64),
    /// no run with more than this many times the first run's hexes (by the cube of the cells).
    pub max_growth: f64,
}

pub const TARGET: Target = Target { runs: 5, shrink_margin: 0.9, shrink_range: (0.5, 0.9), max_growth: 16.0 };

/// Local refinement (off unless asked for): where the first mesh strays, the sculpted hexes split
/// by three.
#[derive(Debug, Clone, Copy)]
pub struct Refine {
    /// Local refinement (`hex::refine`, `pipeline::run`, off unless asked for): where the mesh
    /// strays from the surface by more than this share of the diagonal (the fidelity asked of a
    /// mesh at about 50,000 hexes),
    pub above_rel_diag: f64,
    /// the sculpted hexes whose centre lies within this many cells of a sample that far off are
    /// split in three each way (`hex::refine::PARTS`) (27ths off the solid left out, transition
    /// templates round them), and the part is meshed again. Refined meshes came out farther from
    /// the surface, not nearer, also where the cells are finer, and smoothing took ten times as
    /// long: the stages after the grid still judge moves by the one cell size, and transitions meet
    /// the boundary in quads far from square; so the stage stays off by default. Evidence: fixtures
    /// (docs/tolerances.md).
    pub reach_rel_h: f64,
    /// at most this many times, each round refining round the samples of all rounds before.
    pub rounds: usize,
}

pub const REFINE: Refine = Refine { above_rel_diag: 1e-3, reach_rel_h: 0.9, rounds: 2 };
