//! Every tolerance and tuning constant of hexsculpt, with the reason for its value.
//!
//! Lengths are relative to the cell size `h` or to the bounding-box diagonal of the input, and are
//! turned into absolute numbers once, after loading. Sign decisions never use these: they go
//! through the exact predicates in [`crate::predicates`].

/// Verdict's `VERDICT_DBL_MIN`: a Jacobian column with squared length at or below this is a
/// degenerate (collapsed) edge, and the hex counts as degenerate, not as perfect.
pub const DEGENERATE_LENGTH_SQ: f64 = 1.0e-30;

/// Vertices closer than this fraction of the input's bounding-box diagonal are one vertex.
/// CAD exporters write binary STL in f32 and compute shared corners separately, so copies of one
/// corner differ by a few f32 ulps (about 1e-7 relative); 1e-5 of the diagonal welds those and
/// jitter of 1e-6, and is still far below any real feature (10 µm on a 1 m part).
pub const WELD_REL_DIAG: f64 = 1.0e-5;

/// Fraction of `h` by which a grid cell is grown before the triangle/cell overlap test that
/// decides "touches the solid". The overlap test is the one floating-point decision of the
/// sculpting rule; growing the cell makes it conservative (a cell that touches is never dropped;
/// a cell within 1e-9 h of the surface may be kept, which is harmless).
pub const TOUCH_MARGIN_REL_H: f64 = 1.0e-9;

/// Slots narrower than the cells: a kept cell whose centre is outside the solid is dropped when,
/// along exactly one axis, a grid line through one of its edges leaves the solid and comes back
/// within this many nodes beyond the cell on either side (`grid::classify::open_slots`). The
/// "touches the solid" rule fills such a gap: featuretype's pocket ends in a cusp whose last 1.8
/// cells were filled (its farthest point from the mesh, 1.98 % of the diagonal). With 2, 27 cells
/// go, the cusp's among them, and its farthest point comes to 0.9 cells (1.1 %); the gear's tooth
/// roots lose cells too and come out better (0.371 to 0.394). Counting only the nodes strictly
/// inside as the solid (not those on it) took the bracket to 0.300; asking every line through the
/// cell's edges to come back left the cusp filled (1.94 %) and the gear at 0.307.
pub const SLOT_REACH_NODES: usize = 2;

/// Cells within this many cells of a round CAD loop, across its axis, are not taken for slots:
/// a grid line near a hole's wall crosses the hole along a chord shorter than the reach, and
/// small holes have their column of cells (`grid::orient`). Without it the bracket's two wide
/// holes lost 80 cells and its Hausdorff distance went from 0.137 % to 0.170 % of the diagonal.
pub const SLOT_CIRCLE_MARGIN_REL_H: f64 = 2.0;

/// Default target hex count when neither `--size` nor `--cells` is given: about what an analyst
/// runs a first linear-static check on, and what the quality bar of the project is stated at.
pub const DEFAULT_TARGET_HEXES: usize = 50_000;

/// Cell-size search: relative precision of the bisection on `h` for a target hex count.
pub const SIZE_SEARCH_REL: f64 = 1.0e-3;

/// Estimated peak bytes per hex of a whole run (measured by the benchmark: well under this).
/// Used to refuse runs that would not fit in memory before allocating them.
pub const BYTES_PER_HEX_ESTIMATE: f64 = 600.0;

/// Largest node count addressable by the u32 node ids of [`crate::hex::HexMesh`].
pub const MAX_NODES: u64 = u32::MAX as u64 - 1;

/// Baseline fit: the first interior layer (the sculpted grid's boundary nodes, once a pillow
/// layer is added outside them) starts this fraction of `h` inside the surface, below its
/// projection. Half a cell keeps both the pillow hex and the next hex about half a cell thick.
pub const PILLOW_DEPTH_REL_H: f64 = 0.5;

/// Largest length, in units of the pillow depth, of a tucked node's offset: the least-squares
/// offset grows without bound as two faces close into a knife edge; beyond a corner's sqrt(3) the
/// extra length only pushes nodes through the opposite face.
pub const PILLOW_MAX_OFFSET: f64 = 2.0;

/// Two corners of one hex closer than this fraction of `h` make it degenerate for the optimiser:
/// the scaled Jacobian, which normalises edge lengths, would rate a hex with a 1e-7 h edge fine.
pub const MIN_EDGE_REL_H: f64 = 1.0e-3;

/// In the optimiser's objective a sound hex counts for no more than its shortest edge over this
/// fraction of `h` (an edge of 0.01 h: 0.2). The scaled Jacobian normalises lengths away, so
/// without this the smoothing squashes hexes into slivers whose corners turn on round-off.
pub const THIN_EDGE_REL_H: f64 = 0.05;

/// A hex with an edge shorter than this fraction of `h` is a sliver, counted in the quality
/// report: sound by its scaled Jacobian, but a tiny stable time step and a stiff corner to a solver.
pub const SLIVER_EDGE_REL_H: f64 = 0.01;

/// The run warns when its Hausdorff distance to the input exceeds this many cells: a feature
/// thinner than the cells (a cusp, a slot, a hole that closed) was not resolved.
pub const FIDELITY_WARN_REL_H: f64 = 1.0;

/// The input surface's distance to the mesh is read at points this many cells apart at most
/// (`fidelity::surface_samples`): along its triangles' edges and, on curved patches, across
/// them. Read at the triangles' vertices, edge midpoints and centroids only, long thin triangles
/// (a cylinder's wall, a wall of featuretype's that is one triangle wide) are read at a few
/// points along their length, and with each quad split at its centre only, the run measured the
/// gear at 0.023 % of the diagonal and the thin ring at 0.040 % where a reader splitting the quads
/// finds 0.038 % and 0.054 %; now 0.040 % and 0.056 % (the quads split the farther way).
pub const SURFACE_SAMPLE_STEP_REL_H: f64 = 0.33;

/// A boundary node closer than this (relative to `h`) to its closest surface point is "on" the
/// surface, and the surface normal of its triangle is used as its outward direction.
pub const ON_SURFACE_REL_H: f64 = 1.0e-6;

/// Laplacian sweeps of the interior nodes after the first fit, and how many of them are plain
/// (every move kept); the rest keep a move only if the node's worst hex does not get worse.
/// Measured on the fixtures: all plain leaves 4x more inverted hexes on sharp CAD parts, none
/// plain leaves smooth parts' minimum 0.1 lower; two plain sweeps untangle the tucked layer.
pub const LAPLACE_SWEEPS: usize = 8;
pub const LAPLACE_PLAIN_SWEEPS: usize = 2;

/// Sweeps of tangential smoothing of the surface nodes (projected back to the surface by CGAL
/// after each sweep; a move is kept only if no incident hex gets worse than the worst before).
pub const SURFACE_SWEEPS: usize = 4;

/// Quality optimisation: nodes of hexes with a scaled Jacobian below this are optimised.
pub const OPTIMISE_BELOW_SJ: f64 = 0.6;

/// Quality optimisation: outside the untangling passes, a move that keeps a node's worst hex may
/// still be taken for a lower sum over its hexes of `(1 - sj)^2 + OPTIMISE_SHORTFALL_WEIGHT *
/// (OPTIMISE_TARGET_SJ - sj)^4` (shortfall counted above zero only). The squares alone favour the
/// node's good hexes and leave plateaus of poor ones that no single node can lift; the shortfall
/// term spends the moves on the poor ones, so that nodes make room for their neighbours.
pub const OPTIMISE_TARGET_SJ: f64 = 0.6;
pub const OPTIMISE_SHORTFALL_WEIGHT: f64 = 100.0;

/// Quality optimisation passes over the flagged nodes. Measured over featuretype, plate_holes and
/// the gear at six sizes and the boss at three: 24 passes leave 3,131 hexes below 0.3 and a mean
/// minimum of 0.142, 36 passes 2,701 and 0.160 in 7 % more time, 48 passes 2,559 and 0.168 in
/// 19 % more.
pub const OPTIMISE_PASSES: usize = 36;

/// Then at most this many passes over the nodes of the hexes still below `FOCUS_BELOW_SJ` only,
/// as Sculpt spends its last passes on its worst hexes. With the pattern moves (`hex::smooth`),
/// over the same 21 runs: 2,327 hexes below 0.3 and a mean minimum of 0.211 after the 36 passes
/// below 0.6, 2,153 and 0.214 after these (72 such passes: 2,128 and 0.215).
pub const FOCUS_PASSES: usize = 36;
pub const FOCUS_BELOW_SJ: f64 = 0.3;

/// After the places round inverted and flat hexes and round those below [`FOCUS_BELOW_SJ`], the
/// places round hexes below this are smoothed again in other orders too (`hex::smooth::resmooth::BARS`),
/// a place taken only where it comes out with a higher minimum and every node on its role:
/// where a perturbation far away (one more plane through the grid) leaves smoothing at another of
/// its local optima, the bracket's counterbore rim came out at 0.324 instead of 0.415.
pub const RESMOOTH_POOR_BELOW_SJ: f64 = 0.4;

/// Smoothing: in the last optimisation phase, a node may let its worst hex fall to this for a
/// lower sum over its hexes, and the nodes around the hexes below [`FOCUS_BELOW_SJ`] move too:
/// a node with room to give makes room for a neighbour's poor hex, which no move of that hex's
/// own nodes raises.
pub const FOCUS_KEEP_SJ: f64 = 0.35;

/// After smoothing, the nodes of the hexes below this go towards their hexes' best-fitting boxes
/// (see [`crate::hex::smooth::regularise`]), at most [`REGULARISE_PASSES`] times, a node's worst hex
/// falling no lower than [`REGULARISE_KEEP_SJ`] (nor than it was).
pub const REGULARISE_BELOW_SJ: f64 = 0.97;
pub const REGULARISE_KEEP_SJ: f64 = 0.6;
pub const REGULARISE_PASSES: usize = 8;
/// The passes stop once the mean scaled Jacobian reaches this, or gains less than
/// [`REGULARISE_MIN_GAIN`] in a pass. A mean this high is left as it is: on the 1M-hex torus
/// (0.956) eight passes took 13 s, half the run, for 0.008 more.
pub const REGULARISE_UNTIL_MEAN_SJ: f64 = 0.95;
pub const REGULARISE_MIN_GAIN: f64 = 5.0e-4;

/// Quality optimisation: pattern-search step lengths, as fractions of the node's shortest
/// incident edge (coarse to fine).
pub const OPTIMISE_STEPS: [f64; 4] = [0.25, 0.1, 0.04, 0.015];

/// Quality summary threshold for "poor" hexes, as in the project's bar.
pub const POOR_SJ: f64 = 0.2;

/// The project's bar for the minimum scaled Jacobian of CAD parts (counted in the summary, and the
/// green verdict of the quality page).
pub const BAR_SJ: f64 = 0.3;

/// A CAD curve point or corner is captured when a mesh edge or node is within this fraction of
/// `h` (the bar's measure); curves are sampled at the same spacing.
pub const CAPTURE_REL_H: f64 = 0.1;

/// The optimiser keeps a curve node's chords this close to their curve at their midpoints, as a
/// fraction of `h` (or no farther than they were). Less than the capture tolerance: the chords
/// of small arcs are shorter than a cell, and the bar is also read against the mesh's own edge
/// length, which is shorter than `h` on such parts (featuretype's boundary edges: 0.85 h at the
/// median). With the capture tolerance itself the optimiser let featuretype's chords round its
/// pockets' rounded corners sag to just over that and captured 97.1 % of its curves at the
/// default size (96.1-97.7 % over twelve sizes); with 0.06 h, 98.1 % (96.9-98.5 %), with the
/// same minimum (0.300 at every size). 0.02 h captured no more and cost plate_holes its minimum
/// (0.42 to 0.34), whose columns' eight-node rims sag 0.08 h.
pub const CHORD_KEEP_REL_H: f64 = 0.06;

/// Default feature angle, degrees: an edge is sharp when its two triangles' normals differ by
/// more than this. CAD exporters tessellate fillets and cylinders with steps of a few degrees to
/// about 20 (a quarter-round fillet in four or more facets), which stay smooth; machined edges are
/// 90 degrees or close to it, and chamfers 45. 30 degrees splits the two groups with room on
/// both sides.
pub const FEATURE_ANGLE_DEG: f64 = 30.0;

/// A patch is planar when every vertex lies within this fraction of the diagonal of its
/// best-fit plane: a few f32 round-offs of a CAD export (same reason as the weld tolerance).
pub const PLANAR_REL_DIAG: f64 = 1.0e-5;

/// A planar patch's area vectors add up to at least this fraction of its area (all normals within
/// about 0.8 degrees of each other on average); symmetric curved patches add up to much less.
pub const PLANAR_NORMAL_COS: f64 = 0.9999;

/// A curve is straight when every vertex lies within this fraction of the diagonal of the
/// segment between its ends.
pub const STRAIGHT_REL_DIAG: f64 = 1.0e-5;

/// A planar patch is aligned with a grid axis when its normal is within this angle (degrees) of
/// it. CAD faces meant to be parallel are so to f32 round-off; a degree catches them all and is
/// still far from any intentional draft angle worth resolving with a rotated grid.
pub const ALIGN_ANGLE_DEG: f64 = 1.0;

/// Grid planes placed through aligned planar faces closer than this fraction of `h` to each other
/// are merged (the larger face keeps its plane), so that no cell is thinner than this.
pub const MIN_CELL_REL_H: f64 = 0.4;

/// A closed CAD curve is a circle for the grid's columns (`grid::orient`) if its vertices lie
/// within this fraction of its radius of a circle across a frame axis.
pub const CIRCLE_ROUND_REL_R: f64 = 0.02;

/// Fewer vertices than this do not tell a circle from a polygon: such a loop gets no column.
pub const CIRCLE_MIN_VERTICES: usize = 6;

/// Circles of radius up to this many cells get a column of cells through them. A grid of cells no
/// wider than about one cell always has one inside a circle of radius sqrt(2) cells; up to this
/// radius the column also sets how many nodes go round the rim (see `grid::orient`): the bracket's
/// small hole (radius 1.9 cells) had eight irregular ones, its wall up to 0.44 of a cell off the
/// mesh, and has twelve with a column of three by three cells (Hausdorff 0.37 % of the diagonal to
/// 0.17 %). Larger circles with columns of four by four came out worse (0.18 %, minimum 0.34); larger
/// ones get columns of more cells ([`CIRCLE_EVEN_MAX_REL_H`]).
pub const CIRCLE_COLUMN_MAX_REL_H: f64 = 3.0;

/// Circles of radius up to this many cells, larger than [`CIRCLE_COLUMN_MAX_REL_H`], get a column
/// too, of the fewest cells across that keep the chords between its 4k boundary nodes, evenly
/// spread, within [`CIRCLE_COLUMN_SAG_REL_DIAG`] of the diagonal, its cells at most one wide and
/// at least [`CIRCLE_COLUMN_MIN_CELL_REL_H`]. Such a hole stays open without, but the staircase of
/// the cells round it spreads its boundary nodes unevenly: the bracket's holes (radius 3.75
/// cells) had quads of up to 24 degrees of arc round their walls next to ones of 8, which lay up
/// to 0.135 % of the diagonal off the mesh; with columns of six by six cells the bracket is
/// 0.114 % off at its farthest (its small hole's wall then, 0.088 % since that hole gets four by
/// four cells, [`CIRCLE_LOOP_OFF_REL_DIAG`]), and at cell sizes of 1.2, 1.45 and
/// 1.6 0.110, 0.128 and 0.120 % instead of 0.121, 0.216 and 0.263 %. It holds for bosses too:
/// the cylinder on a plate and the plate with a hole at cell size 0.16 (radius 4.4 cells), and
/// the cylinder at 0.25 (4 cells), are 0.063, 0.088 and 0.065 % off instead of 0.106, 0.240 and
/// 0.141 %, with 20 to 120 % more hexes (3,100 to 7,600).
pub const CIRCLE_EVEN_MAX_REL_H: f64 = 5.0;

/// Half the width of that column, as a fraction of the circle's radius: its cells' corners lie at
/// 0.85 of the radius from the centre, inside the circle.
pub const CIRCLE_COLUMN_HALF_REL_R: f64 = 0.6;

/// A column's cells are at least this many cells wide: across smaller holes (radius under 0.83
/// cells) the pillow and the chains have too little room and left hexes inverted; such a hole
/// is closed and the run says so.
pub const CIRCLE_COLUMN_MIN_CELL_REL_H: f64 = 0.5;

/// ... but a column of up to three by three cells may have cells down to this many cells wide,
/// if that brings the chords round its circle within [`CIRCLE_COLUMN_SAG_REL_DIAG`] of the
/// diagonal (evenly spread; smoothing spreads them up to half as far again). plate_holes' holes
/// (radius 1.06 cells) have eight nodes round their walls with two by two cells, spread 34 to 51
/// degrees apart, their walls up to 0.107 % of the diagonal off the mesh; with three by three
/// cells twelve, 0.056 % off, the minimum 0.422 -> 0.393.
pub const CIRCLE_COLUMN_MIN_FINE_CELL_REL_H: f64 = 0.4;
pub const CIRCLE_COLUMN_SAG_REL_DIAG: f64 = 5.0e-4;

/// A column of up to three by three cells gets a fourth where the round loop itself, the input's
/// polygon, lies farther than this fraction of the diagonal (the Hausdorff distance the mesh aims
/// at) from the chords of its 12 rim nodes, however they are turned, and no farther from the 16
/// of four by four (cells still [`CIRCLE_COLUMN_MIN_FINE_CELL_REL_H`] wide): the bracket's small
/// hole, a 16-gon of radius 1.9 cells, is 0.115 % off any 12 nodes spread evenly on it (its
/// corners stand out of their chords), at most 0.089 % off 16; the bracket went from 0.114 % to
/// 0.100 % (0.088 % once the places round hexes below [`RESMOOTH_POOR_BELOW_SJ`] were smoothed
/// again). Measured against the circle instead (the chords of 12 nodes more than
/// [`CIRCLE_COLUMN_SAG_REL_DIAG`] inside it), featuretype's small holes would get four by four
/// too, and its minimum fell to 0.247 and its curve capture to 96.7 %.
pub const CIRCLE_LOOP_OFF_REL_DIAG: f64 = 1.0e-3;

/// A circle round a column's axis, larger than the column's circle, gets its own planes up to
/// this many cells of radius.
pub const CIRCLE_RING_MAX_REL_H: f64 = 2.5;

/// Circular arcs of curves given columns like small holes' (`orient::arcs_of`; a pocket's rounded
/// corners, a slot's ends): runs of at least this many points of the curve on one circle,
pub const ARC_MIN_POINTS: usize = 4;
/// stepping at most this many degrees from point to point,
pub const ARC_MAX_STEP_DEG: f64 = 45.0;
/// the largest step at most this many times the smallest (a tessellated arc steps evenly; a
/// straight run beside it fits a wide circle too),
pub const ARC_STEP_SPREAD: f64 = 2.0;
/// and turning through at least this many degrees. On featuretype at 34,000 cells (49,366
/// hexes), its curve samples within 0.1 h went from 98.8-99.3 % (45,000-58,000 hexes without) to
/// 99.4 % and its straddling quads from 13-31 to 3.
pub const ARC_MIN_TURN_DEG: f64 = 60.0;

/// A flat part of a curved patch (a face blended into its neighbours by tangent fillets, which
/// the feature graph joins into one smooth patch with them) gets a grid plane when it spans at
/// least this many cells in both directions of its plane (see `grid::orient`).
pub const FLAT_PART_MIN_EXTENT_REL_H: f64 = 1.0;

/// ... and covers at least this many cells (`h` squared). Measured: the filleted bottom and sides
/// of `plate_holes.stl` (95 to 5,400 cells) on grid planes lift its minimum scaled Jacobian from
/// 0.026 to 0.281 at the default size and leave no inverted hex at any of six sizes (five
/// before); planes through featuretype's filleted boss and pocket walls too (10 to 40 cells)
/// lowered its minimum at five of six sizes, to 0.006 at the default, and left two hexes
/// inverted. Facet strips of a tessellated cylinder along the frame's axes can pass (the
/// cylinder fixture's: 1.1 by 90 cells); on it the minimum stays at 0.60.
pub const FLAT_PART_MIN_AREA_REL_H2: f64 = 50.0;

/// Candidate grid frames are built from pairs among this many largest planar patches.
pub const FRAME_CANDIDATE_PATCHES: usize = 16;

/// The oriented bounding box is computed on at most this many vertices (every k-th one of the
/// canonical order): CGAL's optimisation costs seconds on 100k points, and a few thousand give a
/// box within a fraction of a percent of the full one.
pub const OBB_MAX_POINTS: usize = 2000;

/// Sub-blocks: the grid is cut into blocks of this many cells a side; blocks that neither meet a
/// triangle's bounding box nor lie inside the solid are skipped without classifying their nodes.
pub const BLOCK_CELLS: usize = 4;

/// A part must be at least this many cells thick across its thinnest extent (in the grid's frame):
/// with fewer, the layers from its two sides meet and the hexes between them cannot be valid.
pub const MIN_CELLS_ACROSS: f64 = 2.0;

/// Relative round-off: two areas, extents or scores this close (relative) are equal, so that a
/// rotated copy of a part makes the same choices as the part.
pub const ROUND_OFF_REL: f64 = 1.0e-9;

/// Vectors whose normalised dot product is below this are orthogonal (the edges of CGAL's
/// oriented box, which it computes in floating point).
pub const ORTHOGONAL_COS: f64 = 1.0e-6;

/// Distinct nodes closer than this fraction of the mesh's diagonal coincide: far below any node
/// spacing, far above round-off.
pub const COINCIDENT_REL_DIAG: f64 = 1.0e-9;

/// The optimiser's smallest improvement worth a move (scaled Jacobian units): below it, moves
/// would only chase round-off.
pub const OPTIMISE_MIN_GAIN: f64 = 1.0e-12;

/// Regularisation of the least-squares tuck direction, relative to the normals' sum.
pub const LSQ_REGULARISATION: f64 = 1.0e-9;

/// Bounds of the cell-size search, in units of the cube root of the volume.
pub const SIZE_SEARCH_BOUNDS: (f64, f64) = (1.0e-6, 1.0e3);

/// Curve chains: an edge's cost is its length times `1 + (d / (CHAIN_DIST_REL_H h))^2`, with `d`
/// the distance of its midpoint to the curve, so a chain keeps within a fraction of a cell of
/// the curve wherever the boundary offers such a path.
pub const CHAIN_DIST_REL_H: f64 = 0.3;

/// Curve chains and corners use boundary nodes within this many cells of the curve or corner
/// (a sculpted boundary lies within a cell diagonal of the surface).
pub const CHAIN_BAND_REL_H: f64 = 2.0;

/// Passes over the curves again when some found no path among the chains before them: each with
/// the curves left out so far chained first (see `hex::capture::assign`).
pub const CHAIN_REORDERS: usize = 4;

/// The band a curve's chain is looked for in again, in cells, when none runs within
/// `CHAIN_BAND_REL_H`. In a frame across a re-entrant edge the staircase stands off the edge by
/// up to about two cells (the cells in the notch that touch neither face are dropped): the
/// rotated L-block's re-entrant edge, meshed in its input's axes, had no chain within two cells and
/// was left out (its Hausdorff distance 0.82 % of the diagonal); within three it is chained.
pub const CHAIN_BAND_WIDE_REL_H: f64 = 3.0;

/// A closed curve shorter than this many cells is not chained: its loop would run around a
/// single node or quad. A round hole down to the smallest that gets a column of cells (radius
/// 0.83 cells, `CIRCLE_COLUMN_MIN_CELL_REL_H`, 5.2 round) has eight nodes round its rims.
pub const MIN_LOOP_REL_H: f64 = 5.25;

/// A region that its chains name as one patch, where a curve beside a patch its quads lie nearest
/// was left out, keeps that patch only if at least this share of its quads lie nearest it
/// (otherwise a patch inside it lost its curves). Asked of every region, it sent the gear's
/// tooth tips at 80,000 and 83,000 cells quad by quad: the staircase between a tip's chains has
/// as many risers nearer the flank beyond, and those went there, past the chain, folding the
/// boundary along the tip's edges (21 and 31 hanging nodes, one hex inverted).
pub const REGION_MIN_SHARE: f64 = 0.5;

/// A region no chain names takes its most common nearest patch only if that holds this share.
pub const REGION_UNLABELLED_SHARE: f64 = 0.75;

/// Curve chains: weight of the mismatch between the normals of the quads beside a chain edge and
/// those of the patches beside the curve (see `hex::capture::assign`).
pub const CHAIN_NORMAL_WEIGHT: f64 = 2.0;

/// Jacobi sweeps that relax the pillowed boundary on the surface before the layer under it is
/// placed (see `hex::fit`).
pub const BOUNDARY_RELAX_SWEEPS: usize = 10;

/// Untangling of the pillowed boundary on the surface before the layer under it is placed (see
/// `hex::fit`): the nodes of boundary quads whose worst corner (sine of its angle about the
/// surface normal) is below `BOUNDARY_UNTANGLE_BELOW` move, for at most this many passes, each
/// within `BOUNDARY_UNTANGLE_REACH_REL_H` of `h` of where it started.
pub const BOUNDARY_UNTANGLE_PASSES: usize = 40;
pub const BOUNDARY_UNTANGLE_BELOW: f64 = 0.3;
pub const BOUNDARY_UNTANGLE_REACH_REL_H: f64 = 0.5;
/// Smoothing: no move of a surface node brings a corner of its boundary quads below this sine
/// (a corner within about 9 degrees of flat or of folding back) unless it was lower already and
/// rises (see `hex::smooth`).
pub const SKIN_FLOOR_SINE: f64 = 0.15;

/// Curve chains: weight of a chain edge's component against the curve's direction.
pub const CHAIN_BACKWARD_WEIGHT: f64 = 20.0;

/// Curve chains: path costs and node distances are compared in whole units of this fraction of
/// `h`, so that round-off does not break near-ties differently for a moved part. Coarse enough
/// for single-precision files: with 1e-6 h, the costs of two symmetric paths differed by more
/// than a unit in one pose of featuretype and not in another, and the chains with them.
pub const CHAIN_QUANTUM_REL_H: f64 = 1.0e-3;
/// Capture: corners, curves and a loop's first vertex are ordered by their position in the grid's
/// frame in whole units of this fraction of `h`: coarse enough that positions equal on the part
/// (curves starting on one plane, the two vertices of a circle at its leftmost) stay equal
/// through a single-precision file of the part moved, so their ties break the same way.
pub const ORDER_QUANTUM_REL_H: f64 = 1.0e-3;

/// Curve chains: weight of the square of `1 - |cos|` of a chain edge's angle with the curve, so that
/// a chain does not climb across its curve (small for the 45-degree steps of a zigzag).
pub const CHAIN_ACROSS_WEIGHT: f64 = 4.0;

/// Capture by chains: a CAD corner closer than this many cells to another one gets no node (and
/// its curves no chain): the grid cannot resolve the feature between them.
pub const CORNER_SPACING_REL_H: f64 = 1.0;

/// Tight turns of convex curves made corners (`FeatureModel::with_tight_turns`): the turn is read
/// between the chords reaching this many cells along the curve either side of a vertex. At 0.25,
/// featuretype's pocket gets corners at the two rounded tips of its top edge, and 99.1 % of its
/// curve samples are captured within 0.1 h instead of 98.1 % with none (its slots opened either
/// way); 0.1 finds only the sharper tip (98.8 %).
pub const TURN_WINDOW_REL_H: f64 = 0.25;

/// The model with the tight turns of re-entrant curves too (kept where the chains allow, turn by
/// turn) reads every turn between the chords reaching this many cells either side. At 0.25,
/// featuretype's floor-level rounded tip (radius about 0.4 cells, where its freeform wall meets
/// the floor) turns by just under the feature angle at the default size and got no corner: the
/// chain cut across it, 0.129 % of the diagonal off and its curve 0.12 h off at 35,000 and 70,000
/// cells. At 0.28 to 0.35 it gets one, and the default mesh strays 0.108 % (minimum 0.300); 0.4
/// gives 0.130 %. Other parts (plate_holes, the bracket, the boss, the hole, the gear, the
/// cylinder, the blocks) are unchanged.
pub const REENTRANT_TURN_WINDOW_REL_H: f64 = 0.3;

/// A size chosen for a hex count is raised this many times at most for the planes of the
/// columns along circular arcs (each round counts the hexes the grid would give at the new size).
pub const ARC_SIZE_ROUNDS: usize = 3;

/// Tight folds made curves (`FeatureModel::with_tight_folds`): the turns at their ends are read
/// between chords reaching this many cells along the curves (tighter than a tip made a corner).
pub const FOLD_WINDOW_REL_H: f64 = 0.1;

/// Tight folds: the two tight turns a fold joins are at most this many cells apart. featuretype's pocket cusp, a wall rounded with a radius of
/// about a quarter of a cell between a tip of its top edge and one of its floor's, is 2.2 to 2.8
/// cells tall at 35,000 to 65,000 cells.
pub const FOLD_MAX_REL_H: f64 = 8.0;

/// Tight folds: the path of surface edges between the two turns is at most this many times as
/// long as the distance between them (it runs straight along the fold).
pub const FOLD_STRAIGHT: f64 = 1.05;

/// Tight folds: the axis each of the two curves turns about at its tight turn lies within this
/// many degrees of the fold (a rounded edge extruded along the fold, crossed by the two curves).
pub const FOLD_AXIS_DEG: f64 = 20.0;

/// Hanging nodes: a node within this fraction of a boundary edge's length of the edge, and that
/// far from its ends, lies on it.
pub const HANGING_REL_EDGE: f64 = 1.0e-6;

/// Pillow fit: a tucked node nearer the surface than this fraction of its depth has gone through
/// a feature thinner than the layer, and its depth is halved, at most `TUCK_HALVINGS` times.
pub const TUCK_CLEARANCE: f64 = 0.5;
pub const TUCK_HALVINGS: usize = 3;

/// A side copy at a corner where two split chains meet a re-entrant curve stays free on the
/// surface while the mesh is untangled and smoothed, then goes onto the curve where no hex around
/// it falls below this (or below where it already was).
pub const ON_CURVE_KEEP_SJ: f64 = 0.3;

/// A chain of collapsible edges with an edge whose middle is within this many cells of a sharp
/// CAD curve, running along it, is not zipped: its hexes are the ones that capture the curve.
pub const COLLAPSE_CURVE_CLEARANCE_REL_H: f64 = 0.5;

/// Smoothing: a free node whose worst hex is below this scaled Jacobian first tries the exact
/// untangling position (the maximum of its smallest corner Jacobian), within this many times its
/// mean edge length of where it is.
pub const UNTANGLE_BELOW_SJ: f64 = 0.2;
pub const UNTANGLE_REACH: f64 = 0.5;
/// Smoothing: at most this many untangling passes (over the nodes of inverted hexes) before the
/// optimisation passes.
pub const UNTANGLE_PASSES: usize = 24;
/// Smoothing: an untangling move leaves a node at least this fraction of its shortest edge from
/// every other node of its hexes, or no nearer than it was.
pub const UNTANGLE_MIN_GAP_REL_EDGE: f64 = 0.1;
/// Smoothing: the corner Jacobian (of a cube of the node's mean edge: 1) below which the last
/// untangling phase counts a corner short (see `hex::smooth::untangle::minimise_deficit`).
pub const UNTANGLE_DEFICIT_TARGET: f64 = 0.2;
/// Smoothing: a hex with a scaled Jacobian at most this is flat (a corner's edges coplanar, as
/// where three nodes of a boundary quad lie on one straight curve: zero up to round-off, of either
/// sign once the mesh is rotated back) and is untangled like an inverted one.
pub const FLAT_SJ: f64 = 1.0e-6;
/// Smoothing: a curve node at a straight or reflex turn of its chain inside a boundary quad of a
/// hex with a scaled Jacobian at most this (inverted or flat) leaves the curve for the patch
/// beyond it. Not for merely poor hexes: the quad then folds across its diagonal, off the surface
/// (on the plate with a boss, releasing below 0.05 lifts the Hausdorff distance from 0.05 to 0.33 %).
pub const RELEASE_BELOW_SJ: f64 = FLAT_SJ;
/// After the optimisation passes, the same release at hexes still below `RELEASE_POOR_BELOW_SJ`,
/// for turns inside a quad whose angle has a sine at most `RELEASE_POOR_MAX_SINE` (more than 150
/// degrees), followed by more passes over the hexes below 0.3: a curve node there holds its quad
/// nearly straight, and the optimiser cannot lift the hex under it. Over featuretype, plate_holes
/// and the gear at six sizes and the cylinder on a plate at three, hexes below 0.2 went from 745
/// to 673 and below 0.3 from 2,153 to 1,856 (below 0.2 and a sine of 0.3: 673 and 2,047), with
/// curve capture and Hausdorff distance unchanged (97.8 % and 0.609 % in the mean).
pub const RELEASE_POOR_BELOW_SJ: f64 = 0.3;
pub const RELEASE_POOR_MAX_SINE: f64 = 0.5;
/// Smoothing: such a node, and any curve node let go below, stays within this many cells of
/// the curve it leaves, under the 0.1 h by which curve capture is measured, so its edges still
/// follow the curve.
pub const RELEASE_CURVE_REACH_REL_H: f64 = 0.08;

/// `hex::smooth::resmooth`: a node still off its role once smoothing is done goes towards it by the first
/// of these shares of the way that its hexes allow (the whole way puts it on its role). At
/// featuretype's 42,000 cells 5 of 7 such nodes go, a counterbore's rim node among them; at
/// 60,000 cells 23 of 45, the rest held by their hexes or a short edge.
pub const TOWARD_ROLE_SHARES: [f64; 4] = [1.0, 0.75, 0.5, 0.25];

/// Smoothing: a curve or patch node of a hex that stays inverted goes anywhere on the surface, and
/// if that is not enough, off it; either way by at most this many cells from where it was (what
/// it may cost the Hausdorff distance).
pub const RELEASE_REACH_REL_H: f64 = 0.2;

/// The sculpting paper's rule for ambiguous moves (`--capture paper`): a node whose nearest patch
/// is at least this many cells away counts as "about a cell" away, and looks for another patch
/// within `PAPER_REACH_REL_H` cells (the most a node can move, in the paper), following a
/// neighbour that reaches one within `PAPER_NEIGHBOUR_REL_H` cells.
pub const PAPER_AMBIGUOUS_REL_H: f64 = 0.5;
pub const PAPER_REACH_REL_H: f64 = 3.0;
pub const PAPER_NEIGHBOUR_REL_H: f64 = 1.0;

/// Rows along re-entrant curves (`--reentrant-rows`): only curves at least this many cells long
/// get them. Shorter ones (featuretype's countersink rims, 19 cells round) are too cramped: with
/// rows there too, its minimum went from 0.262 to 0.051.
pub const REENTRANT_ROWS_MIN_LENGTH_REL_H: f64 = 25.0;
/// A copy of a node in a pillowed set of hexes starts this share of the way from the node
/// towards the mean centre of the set's hexes at it (the bracket's minimum with rows: 0.285 at
/// 0.3, 0.301 at 0.5, before the hexes under the rows joined the set).
pub const PILLOW_SET_COPY_SHARE: f64 = 0.5;

/// After smoothing, the patch and curve nodes of the boundary quads that stray more than
/// `FOLLOW_ABOVE_REL_DIAG` of the diagonal from the surface, and within `FOLLOW_NEAR_FARTHEST` of
/// the farthest, slide along their patch or curve to bring them nearer (see `hex::capture::follow`), in up to
/// `FOLLOW_SWEEPS` sweeps; no hex of a node that moves may fall below `FOLLOW_KEEP_SJ` (or the
/// mesh's minimum, if higher) unless it was already. Taking every quad over 0.06 % tried 12,000
/// nodes on featuretype (whose farthest, the tip of its freeform wall's cusp, does not move) and
/// took 6 s there; near the farthest only, 20 ms. At 0.6 instead of 0.8 of the farthest,
/// plate_holes came out farther (0.106 % against 0.099 %, with two by two columns) in twice the
/// time. Without `FOLLOW_MIN_GAIN` the last sweeps moved one node each by the smallest step.
pub const FOLLOW_ABOVE_REL_DIAG: f64 = 0.0006;
/// The stage runs only where the farthest quad strays no more than this share of the diagonal
/// (eight times the Hausdorff bar): farther than that the cause is a feature the cells do not
/// resolve or cells too coarse for the part, which sliding nodes by a fraction of an edge does
/// not mend. featuretype gained 0.04 % at 1.98 % (its freeform wall's cusp, before it was a
/// fold); a 500-triangle part meshed at 300 cells (0.51 %) took four times as long as the rest of
/// its run, for 0.36 %. With the cusp a fold, featuretype's farthest quads are tight rounded tips
/// of that wall, 0.18-0.43 % from it at 35,000-70,000 cells: sliding brings them to 0.16-0.23 %
/// in 0.3-0.7 s (at twice the bar, 0.2 %, the stage ran at two sizes of five).
pub const FOLLOW_WITHIN_REL_DIAG: f64 = 0.008;
pub const FOLLOW_NEAR_FARTHEST: f64 = 0.8;
/// A boundary node whose edge to the node under it is shorter than this share of its other
/// edges also tries moving with that node (the hexes between them are thin).
pub const FOLLOW_THIN_LAYER: f64 = 0.5;
pub const FOLLOW_SWEEPS: usize = 30;
/// ... and stops after a sweep that brought the farthest quad in by less than this share of it.
pub const FOLLOW_MIN_GAIN: f64 = 0.002;
/// The floor a move may take a hex down to (or the mesh's minimum, if higher). It was 0.35, and
/// on featuretype (minimum 0.303) the nodes by its freeform wall's tips, over hexes of 0.33 that
/// smoothing had left at their best, could not move: the farthest stayed at 0.177 % of the
/// diagonal. At 0.3, with curve nodes sliding and nodes over thin hexes moving with the node under
/// them (each of the three alone gained nothing), 0.129 %, every curve sample within 0.1 h, the
/// minimum unchanged. Parts whose minimum is above 0.35 do not see it.
pub const FOLLOW_KEEP_SJ: f64 = 0.3;
/// ... nor take any hex down by more than this, and a move must bring its node's worst quad in by
/// this share of it at least. Without either, the descent crept on by moves that gained little
/// and cost much: featuretype's mean fell from 0.949 to 0.945 turned one way (2,335 moves) and
/// to 0.948 as it is (605 moves), its hexes' first percentile from 0.557 to 0.543. With both:
/// 1,042 and 213 moves, mean 0.9481 and 0.9486, first percentile 0.557; the farthest
/// 0.129 % instead of 0.120 % at the default size (0.121-0.193 % against 0.105-0.210 % over four
/// other sizes); the bracket 0.086 % with mean 0.967 (0.085 % and 0.965 without).
pub const FOLLOW_MAX_SJ_LOSS: f64 = 0.1;
pub const FOLLOW_MOVE_MIN_GAIN: f64 = 0.01;
/// Where single nodes stop, each edge of up to `FOLLOW_GROUP_QUADS` of the farthest quads, and
/// each of those quads whole, tries moving as one (`follow::group_move`), and single nodes go on
/// after them; `FOLLOW_GROUP_ROUNDS` times. On featuretype at the default size 9 such moves, the
/// distance read from the written file with each quad split one way 0.1005 % -> 0.099 % of the
/// diagonal, in 0.3 s more; at 40,000, 48,000 and 66,000 cells 0.107 -> 0.103, 0.104 -> 0.100
/// and 0.104 -> 0.102 %. Three rounds gained no more at these sizes (and at 57,000 cells
/// 0.111 -> 0.110 %, at seven others nothing), in 1.2 s more, and took the first percentile of
/// scaled Jacobian from 0.547 to 0.542 (0.546 with one).
pub const FOLLOW_GROUP_QUADS: usize = 16;
pub const FOLLOW_GROUP_ROUNDS: usize = 1;

/// A curve node where the normals of its two patches (at its nearest points on them) differ by
/// less than this is set off like a patch node as well as along its curve: by the largest offset
/// of its quads along their mean normal. Such a curve is not sharp: it is a tight fold made a
/// curve at the scale of the cells (a rounded tip far narrower than a cell, see
/// `FeatureModel::with_tight_folds`), whose triangles turn a little each. The quads beside it
/// turn sharply and sag (featuretype's freeform wall's tip turns 57 degrees over 0.6 h), and with
/// the fold's nodes on the surface (their chords along it are straight) half that sag was left.
/// A sharp curve (at least [`FEATURE_ANGLE_DEG`]) keeps its chords' offset only: off it along one
/// side's normal the node would leave the other side.
pub const SAG_SMOOTH_CURVE_DEG: f64 = FEATURE_ANGLE_DEG;

/// Boundary nodes set off the surface by half their quads' sag (`hex::capture::sag`) move at most this
/// many cells. Half the sag of a quad a cell wide on a radius of half a cell is 0.13 h; the
/// largest offsets at the default size are 0.014 h (the cylinder), 0.033 h (featuretype) and
/// 0.035 h (plate_holes), so the bound holds only a node whose quads read a sag that is no sag
/// (a quad across a fold).
pub const SAG_OFFSET_MAX_REL_H: f64 = 0.1;

/// `hex::capture::sag`: the nodes of a hex that an offset would take below where it was or the mesh's
/// minimum are set off by these shares of what they were in turn (half, a quarter), then not at
/// all. featuretype at the default size: 4,630 nodes set off, 292 of them with the node under
/// them and 1,231 (held or cut short before) with the nodes round them placed anew
/// (`SAG_PLACE_PASSES`), 3 held on the surface (54 before the last try).
pub const SAG_OFFSET_CUTS: [f64; 2] = [0.5, 0.5];

/// `hex::capture::sag`: a node held or cut short tries last, at its full offset and then by
/// `SAG_OFFSET_CUTS`, with the other free nodes of its hexes and those inside a planar patch
/// placed anew round it: this many passes of a compass search over them, at steps of
/// `OPTIMISE_STEPS` of `SAG_PLACE_STEP_REL_H` cells. featuretype, read from the written file: the
/// default size 0.090 -> 0.076 % of the diagonal, 51,000 cells 0.123 -> 0.104 %, 60,000 0.110 ->
/// 0.093 %, 70,000 0.115 -> 0.094 % (with held nodes only, at the full offset only, 60,000
/// stayed at 0.110 %); at 57,000 the freeform wall's tip stays 0.103 % off with one split, 0.110 %
/// with the other, however the try goes. 1.2 s more on featuretype, 0.1-0.3 s on the rest.
pub const SAG_PLACE_PASSES: usize = 2;
pub const SAG_PLACE_STEP_REL_H: f64 = 0.25;

/// `--max-hausdorff` (`pipeline::run_within`): at most this many runs in all,
pub const TARGET_RUNS: usize = 5;
/// each with cells the last run's times the square root of the target over its distance, times
/// this margin (the distance does not fall smoothly with the cells: featuretype strays 0.129,
/// 0.139, 0.086 and 0.079 % of its diagonal at cells of 0.083, 0.058, 0.051 and 0.045),
pub const TARGET_SHRINK_MARGIN: f64 = 0.9;
/// and that factor kept within this range: cells at least a tenth smaller, at most half;
pub const TARGET_SHRINK_RANGE: (f64, f64) = (0.5, 0.9);
/// no run with more than this many times the first run's hexes (by the cube of the cells).
pub const TARGET_MAX_GROWTH: f64 = 16.0;

/// Local refinement (`hex::refine`, `pipeline::run`, off unless asked for): where the mesh strays
/// from the surface by more than this share of the diagonal (the fidelity asked of a mesh at
/// about 50,000 hexes),
pub const REFINE_ABOVE_REL_DIAG: f64 = 1e-3;
/// the sculpted hexes whose centre lies within this many cells of a sample that far off are split
/// in three each way (`hex::refine::PARTS`) (27ths off the solid left out, transition templates round them),
/// and the part is meshed again. On featuretype (82 samples beyond 0.1 % at the default size,
/// 0.129 %): 466 hexes split, 79,511 hexes, 0.323 %, minimum 0.237; the second round (2,382
/// hexes split) 150,225 hexes, 0.260 %, minimum 0.204: the first mesh is kept (before rows
/// along re-entrant curves were checked, one of them made the first round non-conformal: 79,782
/// hexes, one inverted; the second 145,783 hexes, 0.208 %, inverted ones). Marking the nodes
/// within 0.75 and 1.5 cells instead: 0.214 % (minimum 0.300) and 0.208 % (one inverted). The refined meshes stray farther, also where the cells are finer, and
/// smoothing takes 95-250 s instead of 13 s: the stages after the grid still judge moves by the
/// one cell size, and transitions meet the boundary in quads far from square.
pub const REFINE_REACH_REL_H: f64 = 0.9;
/// at most this many times, each round refining round the samples of all rounds before.
pub const REFINE_ROUNDS: usize = 2;
