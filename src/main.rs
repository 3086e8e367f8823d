//! The `hexsculpt` command: a thin front end over [`hexsculpt::pipeline`].
use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use hexsculpt::grid::orient::FrameChoice;
use hexsculpt::inspect::InspectError;
use hexsculpt::pipeline::{self, Boundary, Capture, Params, PipelineError, Size};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Exit codes: 0 a valid mesh; 1 hexsculpt failed; 2 bad input or an impossible request (no
/// output written); 3 a mesh was written but has inverted hexes or coincident nodes.
const EXIT_FAILURE: u8 = 1;
const EXIT_BAD_INPUT: u8 = 2;
const EXIT_INVERTED: u8 = 3;

#[derive(Parser)]
#[command(
    name = "hexsculpt",
    version,
    about = "All-hexahedral meshes of STL solids, by sculpting an overlay grid.",
    long_about = "hexsculpt turns a closed STL surface (ASCII or binary, e.g. tessellated from a STEP model) into a \
conformal all-hex mesh: a grid of cubes over the part, the cells touching the solid kept, a layer of hexes \
between them and the surface, and the boundary nodes moved onto the surface and smoothed.\n\n\
Exit codes: 0 valid mesh; 1 internal failure; 2 bad input or impossible request (nothing written); \
3 mesh written but some hexes are inverted (not fit for analysis)."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Mesh a solid: `hexsculpt mesh part.stl -o part.vtu`.
    Mesh(MeshArgs),
    /// Describe a solid without meshing it: shells, repairs, CAD features, boxes, a cell size.
    Inspect(InspectArgs),
}

#[derive(clap::Args)]
struct InspectArgs {
    /// Input surface: an STL file (ASCII or binary).
    input: PathBuf,
    /// Print JSON (with every patch, curve and corner) instead of text.
    #[arg(long)]
    json: bool,
    /// Feature angle in degrees: edges whose faces turn by more are sharp CAD edges.
    #[arg(long, default_value_t = hexsculpt::tolerance::INPUT.feature_angle_deg)]
    feature_angle: f64,
}

#[derive(Clone, Copy, ValueEnum)]
enum BoundaryArg {
    /// One layer of hexes between the grid and the surface (every boundary hex has one face on it).
    Pillow,
    /// The paper's hex collapsing: zip each chain of concave staircase edges shut, so that the
    /// hexes beside it keep one boundary face instead of two; then project onto the surface.
    Collapse,
    /// Collapse first, then pillow.
    Both,
    /// Project the grid's own boundary nodes onto the surface (fewer hexes, worse boundary).
    None,
}

#[derive(Clone, Copy, ValueEnum)]
enum CaptureArg {
    /// Each boundary quad goes to its nearest CAD face; edges are captured only where the grid
    /// already runs along them (faces on grid planes). Curved rims come out rounded.
    Nearest,
    /// Every CAD corner gets a node and every CAD curve a chain of mesh edges, chosen globally
    /// (shortest paths along the curve); captures rims and edges the grid does not follow.
    Chains,
    /// The sculpting paper's rule for ambiguous moves: a node about a cell from its nearest face
    /// follows its neighbours to another face within three cells; then as `nearest`.
    Paper,
}

#[derive(Clone, Copy, ValueEnum)]
enum FrameArg {
    /// The input's own x, y, z axes.
    Aabb,
    /// The tight oriented bounding box of the part.
    Obb,
    /// The box, or the frame of planar-face normals that aligns the most planar area.
    Auto,
}

#[derive(clap::Args)]
struct MeshArgs {
    /// Input surface: a closed, manifold STL file (ASCII or binary), in any length unit.
    input: PathBuf,
    /// Output mesh, by extension: `.vtu` (VTK XML, for ParaView and meshio), `.msh` (Gmsh 4.1,
    /// a physical group per body and per CAD face), `.inp` (Abaqus/CalculiX C3D8, an element
    /// surface and a node set per CAD face), `.exo` / `.e` (Exodus II: a block per body, a side
    /// set per CAD face, a node set per CAD curve and corner). Another extension, or a folder
    /// that does not exist, is refused before meshing.
    #[arg(short, long)]
    output: PathBuf,
    /// Cell edge length, in the input's length unit. Default: the size that gives about 50,000 hexes.
    /// Holes down to about 1.7 cells across stay open (the grid passes a column of cells through
    /// small round holes); the summary warns if a narrower hole or gap was closed.
    #[arg(long, conflicts_with = "cells")]
    size: Option<f64>,
    /// Aim for about this many hexes instead of giving a cell size.
    #[arg(long)]
    cells: Option<usize>,
    /// Hausdorff distance to the input the mesh must keep within, in percent of the bounding-box
    /// diagonal (e.g. 0.1): if the mesh at the size asked for (or chosen) strays farther, the part
    /// is meshed again with smaller cells, up to five runs in all, and the first mesh within it is
    /// written (or the nearest, and the summary says the target was not met). The summary and the
    /// report list the runs.
    #[arg(long, value_parser = positive_percent)]
    max_hausdorff: Option<f64>,
    /// Orientation of the grid. Planar faces along its axes also get grid planes through them, and so
    /// do the flat parts of faces blended into their neighbours by fillets.
    #[arg(long, value_enum, default_value = "auto")]
    frame: FrameArg,
    /// Classify the grid in sub-blocks that skip the space away from the surface (`off`: one box).
    #[arg(long, value_parser = ["on", "off"], default_value = "on")]
    blocks: String,
    /// Treatment of the boundary layer.
    #[arg(long, value_enum, default_value = "pillow")]
    boundary: BoundaryArg,
    /// Pillow the hexes along each side of long re-entrant CAD edges once more, where the grid runs
    /// across them (a counterbore's rim, a boss's foot): each gets a row of quads on either side, so
    /// that no quad there has three nodes on the edge. It raised the minimum scaled Jacobian by about
    /// 0.1 on parts with counterbores and bosses (`off`: none).
    #[arg(long, value_parser = ["on", "off"], default_value = "on")]
    reentrant_rows: String,
    /// How the boundary is assigned to CAD corners, curves and faces before nodes move.
    #[arg(long, value_enum, default_value = "chains")]
    capture: CaptureArg,
    /// Worker threads (default: all cores). The mesh is the same for any number.
    #[arg(long)]
    threads: Option<usize>,
    /// Also write the run's summary, statistics and stage times as JSON to this file, and a quality
    /// page (histogram, boundary view, worst hexes) beside it with the extension .html.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Feature angle in degrees: edges whose faces turn by more are sharp CAD edges.
    #[arg(long, default_value_t = hexsculpt::tolerance::INPUT.feature_angle_deg)]
    feature_angle: f64,
    /// Write `.msh` output in Gmsh's binary variant (smaller, faster to read).
    #[arg(long)]
    binary: bool,
    /// Keep every boundary node exactly on the input surface. By default the nodes of curved
    /// faces are set off it by half the sag of their quads, outwards where the face is convex and
    /// inwards where it is concave, so that each quad crosses the surface instead of cutting its
    /// chord: where the sag sets the distance to the input, that distance halves (a round
    /// part meshed with 46,000 hexes: 0.033 % of the diagonal on the surface, 0.019 % set off), and
    /// the volume comes nearer the solid's. Corners and the nodes of flat faces never move off;
    /// the node sets of CAD curves and corners are the same either way.
    #[arg(long)]
    on_surface: bool,
    /// Print nothing but errors and warnings.
    #[arg(short, long, conflicts_with = "verbose")]
    quiet: bool,
    /// Print a line as each stage ends (time so far, what it made, peak memory) even on a
    /// terminal, and after the summary each stage's time and share of the run.
    #[arg(short, long)]
    verbose: bool,
    /// Skip smoothing and optimisation, to look at the fitted mesh itself.
    #[arg(long, hide = true)]
    no_smooth: bool,
    /// Where the mesh strays farther than 0.1 % of the diagonal, mesh again with the grid refined
    /// by three there (in development: the refined meshes do not yet come out nearer).
    #[arg(long, hide = true)]
    refine_far: bool,
}

/// What a run shows while it works. On a terminal, a spinner on stderr with the time so far and
/// the last stage that ended (and, with `--verbose`, that stage's line kept above it); elsewhere
/// (a pipe, a log file, CI) one plain line per stage; with `--quiet`, nothing.
enum Progress {
    Quiet,
    Lines,
    Spinner { bar: indicatif::ProgressBar, verbose: bool },
}

impl Progress {
    fn new(quiet: bool, verbose: bool) -> Self {
        use std::io::IsTerminal;
        if quiet {
            return Progress::Quiet;
        }
        if !std::io::stderr().is_terminal() {
            return Progress::Lines;
        }
        let style = indicatif::ProgressStyle::with_template("{spinner} {elapsed:>4} meshing; last done: {wide_msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_spinner());
        let bar = indicatif::ProgressBar::new_spinner()
            .with_style(style)
            .with_message("reading the input")
            .with_finish(indicatif::ProgressFinish::AndClear);
        bar.enable_steady_tick(std::time::Duration::from_millis(120));
        Progress::Spinner { bar, verbose }
    }

    /// A stage ended: `line` says when, what it made and the peak memory.
    fn stage_done(&self, line: &str) {
        match self {
            Progress::Quiet => {}
            Progress::Lines => eprintln!("{line}"),
            Progress::Spinner { bar, verbose } => {
                if *verbose {
                    bar.println(line);
                }
                // The stage's name and what it made, without the clock the spinner shows.
                let what = line.split_once("] ").map_or(line, |(_, rest)| rest);
                bar.set_message(what.split(" (peak memory").next().unwrap_or(what).trim().to_string());
            }
        }
    }

    fn finish(&self) {
        if let Progress::Spinner { bar, .. } = self {
            bar.finish_and_clear();
        }
    }
}

/// Each stage's time, its share of the run and the peak memory when it ended (`--verbose`).
fn stage_table(report: &pipeline::RunReport) -> String {
    let total = report.total_seconds.max(f64::MIN_POSITIVE);
    let mut s = String::from("stage        seconds  share  peak memory");
    for t in &report.stages {
        s += &format!(
            "\n{:<12} {:>7.2} {:>5.1} % {:>8} MB",
            t.stage,
            t.seconds,
            100.0 * t.seconds / total,
            t.peak_memory / 1_000_000
        );
    }
    s
}

/// A share of the diagonal in percent: positive and finite.
fn positive_percent(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("'{s}' is not a positive percentage")),
    }
}

/// Exit code after an interrupt (128 + SIGINT), as shells report it.
const EXIT_INTERRUPTED: i32 = 130;

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Ctrl-C or a termination signal: remove the output being written, then stop.
    let _ = ctrlc::set_handler(|| {
        let written = hexsculpt::io::atomic::remove_unfinished();
        if written.is_empty() {
            eprintln!("interrupted: no output written");
        } else {
            let names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
            eprintln!("interrupted: {} written before, nothing after", names.join(", "));
        }
        std::process::exit(EXIT_INTERRUPTED);
    });
    let (input, result) = match &cli.command {
        Command::Mesh(args) => (&args.input, mesh(args)),
        Command::Inspect(args) => (&args.input, inspect(args)),
    };
    match result {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            let bad_input = match e.downcast_ref::<PipelineError>() {
                Some(p) => p.is_input_error(),
                None => {
                    e.downcast_ref::<hexsculpt::io::stl::StlError>().is_some()
                        || e.downcast_ref::<RequestError>().is_some()
                        || matches!(e.downcast_ref::<InspectError>(), Some(InspectError::Surface(_)))
                }
            };
            eprintln!("error: {}: {e:#}", input.display());
            ExitCode::from(if bad_input { EXIT_BAD_INPUT } else { EXIT_FAILURE })
        }
    }
}

fn inspect(args: &InspectArgs) -> anyhow::Result<u8> {
    let soup = hexsculpt::io::stl::read_stl(&args.input)?;
    let report = hexsculpt::inspect::inspect(&soup, args.feature_angle)?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("{}: {}", args.input.display(), report.text());
    }
    Ok(0)
}

/// A request that cannot be carried out, found before any work is done (exit code 2).
#[derive(Debug, thiserror::Error)]
enum RequestError {
    #[error("cannot write {0}: unknown extension (the formats are .vtu, .msh, .inp, .exo and .e)")]
    UnknownFormat(PathBuf),
    #[error("cannot write {0}: the folder {1} does not exist")]
    NoFolder(PathBuf, PathBuf),
}

/// The mesh formats, by the output's extension.
#[derive(Debug, Clone, Copy)]
enum Format {
    Vtu,
    Msh,
    Inp,
    Exodus,
}

impl Format {
    fn of(path: &Path) -> Result<Format, RequestError> {
        match path.extension().and_then(|e| e.to_str()).map(|e| e.to_ascii_lowercase()).as_deref() {
            Some("vtu") => Ok(Format::Vtu),
            Some("msh") => Ok(Format::Msh),
            Some("inp") => Ok(Format::Inp),
            Some("exo") | Some("e") => Ok(Format::Exodus),
            _ => Err(RequestError::UnknownFormat(path.to_path_buf())),
        }
    }
}

/// The folder `path` is to be written in exists (found before meshing, not after).
fn check_folder(path: &Path) -> Result<(), RequestError> {
    match path.parent() {
        Some(folder) if !folder.as_os_str().is_empty() && !folder.is_dir() => {
            Err(RequestError::NoFolder(path.to_path_buf(), folder.to_path_buf()))
        }
        _ => Ok(()),
    }
}

fn mesh(args: &MeshArgs) -> anyhow::Result<u8> {
    let format = Format::of(&args.output)?;
    check_folder(&args.output)?;
    if let Some(r) = &args.report {
        check_folder(r)?;
    }
    if let Some(n) = args.threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("cannot start the worker threads")?;
    }
    let size = match (args.size, args.cells) {
        (Some(h), _) => Size::Absolute(h),
        (None, Some(n)) => Size::Cells(n),
        (None, None) => Size::Auto,
    };
    let params = Params {
        size,
        boundary: match args.boundary {
            BoundaryArg::Pillow => Boundary::Pillow,
            BoundaryArg::Collapse => Boundary::Collapse,
            BoundaryArg::Both => Boundary::Both,
            BoundaryArg::None => Boundary::None,
        },
        capture: match args.capture {
            CaptureArg::Nearest => Capture::Nearest,
            CaptureArg::Chains => Capture::Chains,
            CaptureArg::Paper => Capture::Paper,
        },
        feature_angle: args.feature_angle,
        blocks: args.blocks == "on",
        smooth: !args.no_smooth,
        refine: args.refine_far,
        on_surface: args.on_surface,
        reentrant_rows: args.reentrant_rows == "on",
        frame: match args.frame {
            FrameArg::Aabb => FrameChoice::Aabb,
            FrameArg::Obb => FrameChoice::Obb,
            FrameArg::Auto => FrameChoice::Auto,
        },
        ..Params::default()
    };
    let soup = hexsculpt::io::stl::read_stl(&args.input)?;
    let quiet = args.quiet;
    let progress = Progress::new(quiet, args.verbose);
    let line = |line: &str| progress.stage_done(line);
    let out = match args.max_hausdorff {
        Some(percent) => pipeline::run_within(&soup, &params, percent / 100.0, &line)?,
        None => pipeline::run(&soup, &params, &line)?,
    };
    progress.finish();
    let groups = hexsculpt::io::solver::Groups { region: &out.region, side_sets: &out.side_sets, patches: out.patches };
    let written = match format {
        Format::Msh => hexsculpt::io::solver::write_msh(&args.output, &out.fitted.mesh, &groups, args.binary),
        Format::Inp => hexsculpt::io::solver::write_inp(&args.output, &out.fitted.mesh, &groups),
        Format::Exodus => {
            let command_line: Vec<String> = std::env::args().collect();
            let info = hexsculpt::io::exodus::ExodusInfo {
                title: &format!("hexsculpt mesh of {}", args.input.display()),
                command_line: &command_line.join(" "),
                node_sets: &out.node_sets,
            };
            hexsculpt::io::exodus::write_exo(&args.output, &out.fitted.mesh, &groups, &info)
                .map_err(std::io::Error::other)
        }
        Format::Vtu => {
            let fields = hexsculpt::io::vtu::VtuFields {
                scaled_jacobian: &out.scaled_jacobian,
                region: &out.region,
                side_sets: &out.side_sets,
                node_sets: &out.node_sets,
            };
            hexsculpt::io::vtu::write_vtu(&args.output, &out.fitted.mesh, &fields, &out.fitted.on_triangle)
        }
    };
    written.with_context(|| format!("cannot write {}", args.output.display()))?;
    if let Some(r) = &args.report {
        hexsculpt::io::report::write_json(r, &out.report).with_context(|| format!("cannot write {}", r.display()))?;
        let page = r.with_extension("html");
        hexsculpt::io::html::write_html(&page, &out.report, &out.fitted.mesh, &out.scaled_jacobian)
            .with_context(|| format!("cannot write {}", page.display()))?;
    }
    if !quiet {
        println!("{}", out.report.summary());
        if args.verbose {
            println!("{}", stage_table(&out.report));
        }
        println!("wrote {}", args.output.display());
    } else {
        for w in out.report.warnings() {
            eprintln!("{}: {w}", args.input.display());
        }
    }
    Ok(if out.report.valid() { 0 } else { EXIT_INVERTED })
}
