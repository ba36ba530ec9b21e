//! `provis render SCENE --camera x,y,z,tx,ty,tz[,fov] -o IMG.hdr|png`: a picture of the
//! solved lighting ([`provis::render`], docs/render.md). `.hdr` keeps the luminance
//! (cd/m² per channel, Radiance's picture format, comparable pixel for pixel with
//! `rpict`); `.png` is tone mapped as the textures are (an exposure, then sRGB).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};
use glam::Vec3;

use super::options::{BudgetOption, SolveOptions};
use super::read::{load_scene, ReadOptions};
use super::solve;

/// How each pixel's luminance is found.
#[derive(clap::ValueEnum, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ShadingArg {
    /// The illuminance gathered at the point seen (direct light exact, with its shadows).
    #[default]
    Gather,
    /// The smooth reconstruction of the elements' radiosity at the point (what the
    /// viewer's textures show).
    Textures,
    /// The radiosity of the element under the point (its exact mean: blocks).
    Elements,
}

/// The arguments of `provis render`.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// Scene file (.wrl, .wrl.gz or .mgf).
    pub scene: PathBuf,
    /// The eye and the point looked at, metres, and the vertical field of view in degrees
    /// (default 50): `x,y,z,tx,ty,tz[,fov]`. Default: the scene's `--viewpoint`.
    #[arg(long, value_name = "x,y,z,tx,ty,tz[,fov]", allow_hyphen_values = true)]
    pub camera: Option<String>,
    /// A `Viewpoint` of the scene (its DEF name or description) as the camera: its
    /// position, its direction and its field of view (VRML's: the smaller side's angle).
    /// Default, without `--camera`: the scene's first viewpoint.
    #[arg(long, value_name = "NAME", conflicts_with = "camera")]
    pub viewpoint: Option<String>,
    /// The picture's size, pixels.
    #[arg(long, value_name = "WxH", default_value = "640x480")]
    pub size: String,
    /// Where pixels take their luminance from.
    #[arg(long, value_enum, default_value_t = ShadingArg::Gather)]
    pub shading: ShadingArg,
    /// With `--shading textures`: the textures with the final gather at texels (every
    /// texel's direct light computed at the texel, docs/textures.md).
    /// `--texel-gather direct`: the direct light only, the reflected light from the
    /// elements' smooth reconstruction.
    #[arg(long, value_enum, value_name = "WHAT", num_args = 0..=1, default_missing_value = "full")]
    pub texel_gather: Option<super::output::TexelGatherArg>,
    /// Exposure k of a PNG (display = sRGB(clamp(k · L · π))); default: the key value over
    /// the picture's log-average luminance, as the textures.
    #[arg(long, value_name = "K")]
    pub exposure: Option<f32>,
    /// A PNG in false colour of the luminance instead (the report's ramp, docs/report.md):
    /// from 0 to MAX cd/m², or `auto` for a round value above the 99th percentile.
    #[arg(long, value_name = "MAX|auto", conflicts_with = "exposure")]
    pub false_colour: Option<String>,
    /// A solution written by `provis solve -o DIR` (DIR/solution.bin) for this scene,
    /// used instead of solving.
    #[arg(long, value_name = "FILE")]
    pub solution: Option<PathBuf>,
    /// The picture: `.hdr` (Radiance RGBE, cd/m²) or `.png`.
    #[arg(short = 'o', long = "out", value_name = "IMG")]
    pub out: PathBuf,
    #[command(flatten)]
    pub solve: SolveOptions,
    #[command(flatten)]
    pub budget: BudgetOption,
    #[command(flatten)]
    pub read: ReadOptions,
}

/// `--size`: (width, height).
fn size(size: &str) -> anyhow::Result<(u32, u32)> {
    size.split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse().ok()?, h.trim().parse().ok()?)))
        .ok_or_else(|| anyhow::anyhow!("--size {size}: give WIDTHxHEIGHT, e.g. 640x480"))
}

/// The camera of viewpoint `name` (or the first) of `scene`, `w × h` pixels.
fn viewpoint_camera(
    scene: &scene::Scene,
    name: Option<&str>,
    size: (u32, u32),
) -> anyhow::Result<provis::render::Camera> {
    let views = provis::render::viewpoints(scene, size);
    let found = views
        .iter()
        .find(|v| name.is_none_or(|n| v.name == n || v.description == n));
    let Some(v) = found else {
        match name {
            Some(n) => {
                bail!("--viewpoint {n}: the scene has no Viewpoint of that name or description")
            }
            None => bail!("the scene has no Viewpoint: give --camera x,y,z,tx,ty,tz[,fov]"),
        }
    };
    v.camera
        .validate()
        .map_err(|e| anyhow::anyhow!("viewpoint '{}': {e}", v.name))?;
    Ok(v.camera)
}

/// The camera of `--camera` and `--size`.
fn camera(spec: &str, size_spec: &str) -> anyhow::Result<provis::render::Camera> {
    let v: Vec<f32> = spec
        .split(',')
        .map(|s| s.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| anyhow::anyhow!("--camera {spec}: give numbers x,y,z,tx,ty,tz[,fov]"))?;
    if v.len() != 6 && v.len() != 7 {
        bail!(
            "--camera {spec}: {} numbers, give 6 or 7 (x,y,z,tx,ty,tz[,fov])",
            v.len()
        );
    }
    let (w, h) = size(size_spec)?;
    let c = provis::render::Camera {
        eye: Vec3::new(v[0], v[1], v[2]),
        target: Vec3::new(v[3], v[4], v[5]),
        fov_deg: v.get(6).copied().unwrap_or(50.0),
        width: w,
        height: h,
    };
    c.validate()
        .map_err(|e| anyhow::anyhow!("--camera {spec} --size {size_spec}: {e}"))?;
    Ok(c)
}

/// Runs `provis render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<ExitCode> {
    let pixels = size(&args.size)?;
    let explicit = args
        .camera
        .as_deref()
        .map(|c| camera(c, &args.size))
        .transpose()?;
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let hdr = match ext.as_deref() {
        Some("hdr") | Some("pic") => true,
        Some("png") => false,
        _ => bail!(
            "{}: the picture must end in .hdr (Radiance RGBE) or .png",
            args.out.display()
        ),
    };
    let false_colour = match args.false_colour.as_deref() {
        None => None,
        Some("auto") => Some(None),
        Some(v) => match v.parse::<f64>() {
            Ok(m) if m.is_finite() && m > 0.0 => Some(Some(m)),
            _ => bail!("--false-colour {v}: give the scale's top in cd/m² or auto"),
        },
    };
    if false_colour.is_some() && hdr {
        bail!("--false-colour makes a PNG: name the picture .png");
    }
    if let Some(k) = args.exposure {
        if !(k.is_finite() && k > 0.0) {
            bail!("--exposure {k}: give a positive number");
        }
    }
    args.solve.init_threads()?;
    let scene = load_scene(&args.scene, &args.read)?;
    let camera = match explicit {
        Some(c) => c,
        None => viewpoint_camera(&scene, args.viewpoint.as_deref(), pixels)?,
    };
    let input = radiosity::from_scene(&scene);
    let solver = match &args.solution {
        Some(path) => solve::read_solution(path, &args.scene, &input)?,
        None => {
            let mut s = solve::new_solver(&input, args.solve.settings(), &args.scene)?;
            let until = radiosity::Until {
                budget: args.budget.budget.map(|b| b.0),
                max_iterations: None,
            };
            solve::solve_showing(&mut s, &until, false, true);
            s
        }
    };
    if args.texel_gather.is_some() && args.shading != ShadingArg::Textures {
        anyhow::bail!("--texel-gather goes with --shading textures (the pixels of the other shadings are not textures)");
    }
    let shading = match args.shading {
        ShadingArg::Gather => provis::render::Shading::Gather,
        ShadingArg::Textures => provis::render::Shading::Textures(radiosity::TextureSettings {
            gather: args
                .texel_gather
                .map_or(radiosity::TexelGather::Off, Into::into),
            ..radiosity::TextureSettings::default()
        }),
        ShadingArg::Elements => provis::render::Shading::Elements,
    };
    let start = std::time::Instant::now();
    let picture = provis::render::render(&scene, &solver, &camera, shading);
    let seconds = start.elapsed().as_secs_f64();
    let file = std::fs::File::create(&args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    let mut w = std::io::BufWriter::new(file);
    if hdr {
        let comment = vec![
            format!("provis render {}", args.scene.display()),
            format!("VIEW= {}", camera.radiance_view()),
            "pixels: luminance per channel, cd/m2 (Rec. 709 weights for Y)".to_string(),
        ];
        provis::render::hdr::write(&picture.image, &comment, &mut w)?;
    } else if let Some(top) = false_colour {
        let lum: Vec<f64> = picture
            .image
            .texels
            .iter()
            .zip(&picture.hit)
            .filter(|(_, &h)| h)
            .map(|(t, _)| f64::from(provis::export::tone::luminance(*t)))
            .collect();
        let top = top.unwrap_or_else(|| provis::report::views::scale_of(&lum));
        std::io::Write::write_all(
            &mut w,
            &provis::report::views::false_colour_png(&picture, top),
        )?;
        println!("false colour: 0 to {top} cd/m²");
    } else {
        // The textures' exposure applies to radiosity B = π L.
        let b = radiosity::Image {
            texels: picture
                .image
                .texels
                .iter()
                .map(|t| t.map(|v| v * std::f32::consts::PI))
                .collect(),
            ..picture.image.clone()
        };
        let k = args
            .exposure
            .unwrap_or_else(|| provis::export::tone::default_exposure([&b]));
        provis::export::image::write_png(&b, k, &mut w)?;
    }
    std::io::Write::flush(&mut w)?;
    let seen = picture.hit.iter().filter(|&&h| h).count();
    println!(
        "wrote {} ({} × {} pixels, {} on surfaces or the sky, {:.2} s)",
        args.out.display(),
        camera.width,
        camera.height,
        seen,
        seconds
    );
    Ok(ExitCode::SUCCESS)
}
