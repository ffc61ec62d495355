//! `resolve` (resolve.comp) against an f64 twin at every pixel (lavapipe,
//! validation on), on inputs the test writes itself: random normals (not
//! unit, as a G-buffer's f16 normals are not), albedos and depths (a fifth
//! of the pixels background), random sector and light visibilities in
//! (0, 1), smooth random sector and classic maps, three cap lights of
//! different sizes that random normals see whole, horizon-clipped and
//! not at all, and a non-constant environment behind. Each pixel is held
//! to its own bound, derived from the lookups' sub-texel precision and
//! f32 (below); every output value must be finite.

mod common;
mod stage_io;

use dirocc::camera::{Camera, View};
use dirocc::env::direction_to_uv;
use dirocc::env::lights::{cap_irradiance, Light};
use dirocc::gpu::{vk, Gpu, Image};
use dirocc::graph::{FrameGraph, ImportState};
use dirocc::occlusion::{value_slot, visibility_tiles, Method};
use dirocc::passes::gbuffer::GBuffer;
use dirocc::passes::resolve::{OutputQuantity, ResolveJob, ResolvePass, ResolveView};
use dirocc::passes::tables::LightTable;
use dirocc::shaders::Shaders;
use glam::{DVec3, Vec3};
use stage_io::sky::{background, lookup_bound, ANGLE, EPS};
use stage_io::{bilinear, Bilinear, Rng};
use std::f64::consts::PI;

const SIZE: [u32; 2] = [48, 32];
/// One prefiltered map (rows on the poles, design.md §3) and the environment.
const MAP: [u32; 2] = [32, 16];
const ENV: [u32; 2] = [64, 32];
const SECTORS: u32 = 5;
/// Half-angles of the three lights (degrees).
const LIGHT_DEGREES: [f64; 3] = [3.0, 10.0, 25.0];

/// The bent normal is stored as snorm16: each component within 1/65534 of
/// unit, so acos(d.y) of the unnormalized vector moves by up to
/// √3/65534 ≈ 2.6e-5 rad more, rounded up to 2^-15.
const BENT_ANGLE: f64 = ANGLE + 1.0 / 32768.0;

struct Inputs {
    depth: Vec<f32>,
    normal: Vec<[f32; 4]>,
    albedo: Vec<[u8; 4]>,
    sector_maps: Vec<[f32; 4]>,
    classic: Vec<[f32; 4]>,
    env: Vec<[f32; 4]>,
    /// Visibility tiles, snorm16 as stored.
    vis: Vec<[i16; 4]>,
    lights: Vec<Light>,
    view: View,
}

/// A smooth random map of `tiles` prefiltered maps stacked: per tile and
/// channel a base level and two low harmonics; the x variation vanishes on
/// the pole rows (sin of the polar angle), as a real map's pole row is one
/// normal.
fn smooth_map(size: [u32; 2], tiles: u32, rng: &mut Rng) -> Vec<[f32; 4]> {
    let [w, h] = size;
    let mut out = Vec::with_capacity((w * h * tiles) as usize);
    for _ in 0..tiles {
        let p: Vec<[f64; 6]> = (0..3)
            .map(|_| {
                let k = 1.0 + (rng.next() * 3.0).floor();
                [
                    rng.range(0.2, 2.0),
                    rng.range(0.05, 0.4),
                    k,
                    rng.range(0.0, 6.3),
                    rng.range(0.0, 0.3),
                    rng.range(0.0, 6.3),
                ]
            })
            .collect();
        for y in 0..h {
            let theta = PI * y as f64 / (h - 1) as f64;
            for x in 0..w {
                let phi = 2.0 * PI * (x as f64 + 0.5) / w as f64;
                let c = |q: &[f64; 6]| {
                    q[0] * (1.0 + q[1] * theta.sin() * (q[2] * phi + q[3]).sin() + q[4] * (2.0 * theta + q[5]).cos())
                };
                out.push([c(&p[0]) as f32, c(&p[1]) as f32, c(&p[2]) as f32, 1.0]);
            }
        }
    }
    out
}

fn snorm(v: f64) -> i16 {
    (v.clamp(-1.0, 1.0) * 32767.0).round() as i16
}

fn inputs() -> Inputs {
    let mut rng = Rng::new(0x5eed_2901);
    let px = (SIZE[0] * SIZE[1]) as usize;
    let normals = common::random_normals(px, 29);
    let (mut depth, mut normal, mut albedo) = (Vec::new(), Vec::new(), Vec::new());
    for n in &normals {
        let background = rng.next() < 0.2;
        depth.push(if background { 1.0 } else { rng.range(0.05, 0.9999) as f32 });
        // Not unit: the shader normalizes what it reads.
        let n = *n * rng.range(0.97, 1.03);
        normal.push([n.x as f32, n.y as f32, n.z as f32, 1.0]);
        albedo.push([0, 1, 2, 3].map(|_| (rng.next() * 256.0) as u8));
    }
    let lights: Vec<Light> = LIGHT_DEGREES
        .iter()
        .enumerate()
        .map(|(i, &deg)| {
            let d = DVec3::new(rng.range(-1.0, 1.0), rng.range(-0.2, 1.0), rng.range(-1.0, 1.0)).normalize();
            let alpha = deg.to_radians();
            let radiance = [[40.0, 30.0, 20.0], [5.0, 8.0, 11.0], [1.5, 1.2, 0.7]][i];
            Light { direction: d.to_array(), solid_angle: 2.0 * PI * (1.0 - alpha.cos()), radiance, energy_share: 0.1 }
        })
        .collect();
    let tiles = visibility_tiles(SECTORS, lights.len() as u32) as usize;
    let mut vis = vec![[0i16; 4]; px * tiles];
    for i in 0..px {
        let bent = common::random_normals(1, 1000 + i as u64)[0];
        vis[i] = [snorm(rng.range(0.0, 1.0)), snorm(bent.x), snorm(bent.y), snorm(bent.z)];
        for j in 0..SECTORS + lights.len() as u32 {
            let (tile, ch) = value_slot(j);
            vis[tile as usize * px + i][ch] = snorm(rng.range(0.0, 1.0));
        }
    }
    let cam = Camera { eye: Vec3::new(2.8, 2.3, 4.4), target: Vec3::new(0.0, 0.45, 0.2), up: Vec3::Y, fov_y_deg: 45.0 };
    Inputs {
        depth,
        normal,
        albedo,
        sector_maps: smooth_map(MAP, SECTORS, &mut rng),
        classic: smooth_map(MAP, 1, &mut rng),
        env: smooth_map(ENV, 1, &mut rng),
        vis,
        lights,
        view: cam.view(SIZE),
    }
}

/// The GPU's output for one method and quantity (RGBA32F per pixel).
fn run(gpu: &Gpu, inp: &Inputs, method: Method, quantity: OutputQuantity) -> Vec<[f32; 4]> {
    let f = |name, format, size, bytes: &[u8]| stage_io::image(gpu, name, format, size, false, bytes);
    let tiles = inp.vis.len() as u32 / (SIZE[0] * SIZE[1]);
    let depth = f("depth", vk::Format::D32_SFLOAT, SIZE, bytemuck::cast_slice(&inp.depth));
    let normal = f("normal", vk::Format::R32G32B32A32_SFLOAT, SIZE, &stage_io::rgba32f(&inp.normal));
    let albedo = f("albedo", vk::Format::R8G8B8A8_UNORM, SIZE, bytemuck::cast_slice(&inp.albedo));
    let multi = method == Method::Multi;
    let (maps_texels, map_tiles) = if multi { (&inp.sector_maps, SECTORS) } else { (&inp.classic, 1) };
    let maps: Image =
        f("maps", vk::Format::R32G32B32A32_SFLOAT, [MAP[0], MAP[1] * map_tiles], &stage_io::rgba32f(maps_texels));
    let env = f("env", vk::Format::R32G32B32A32_SFLOAT, ENV, &stage_io::rgba32f(&inp.env));
    let vis =
        f("visibility", vk::Format::R16G16B16A16_SNORM, [SIZE[0], SIZE[1] * tiles], bytemuck::cast_slice(&inp.vis));
    let lights = LightTable::upload(gpu, &inp.lights).expect("lights");
    let pass = ResolvePass::new(gpu, &Shaders::embedded(), Default::default()).expect("resolve pipeline");
    let bytes = (SIZE[0] * SIZE[1] * 16) as usize;
    let buffer = stage_io::readback_buffer(gpu, bytes);
    let mut g = FrameGraph::new();
    let ready = || ImportState::Ready;
    let gb = GBuffer {
        depth: g.import_image("depth", &depth, ready()),
        normal: g.import_image("normal", &normal, ready()),
        albedo: g.import_image("albedo", &albedo, ready()),
        // The resolve reads no position.
        position: g.import_image("position", &normal, ready()),
        conventions: Default::default(),
    };
    let job = ResolveJob {
        gb,
        maps: g.import_image("maps", &maps, ready()),
        map_tiles,
        env: g.import_image("env", &env, ready()),
        visibility: g.import_image("visibility", &vis, ready()),
        lights: &lights,
        shade_lights: true,
        method,
        view: ResolveView::Shaded,
        view_of: inp.view,
        world_from_map: glam::Mat3::IDENTITY,
        screen: dirocc::passes::screen::Screen::exact(SIZE),
        quantity,
        target: None,
    };
    let hdr = pass.add(&mut g, job);
    let out = stage_io::run_and_read(gpu, &buffer, bytes, g, hdr);
    bytemuck::cast_slice(&out).to_vec()
}

/// A prefiltered map lookup along `d` (resolve.comp's `sample_prefiltered_tile`:
/// texel x = u·W − ½, row = tile·h + v·(h − 1)) and its bound for a direction
/// whose angle may be off by `angle`.
fn prefiltered(texels: &[[f32; 4]], tiles: u32, tile: u32, d: DVec3, angle: f64) -> (Bilinear, [f64; 3]) {
    let uv = direction_to_uv(d);
    let h = MAP[1] as f64;
    let at = [uv.x * MAP[0] as f64 - 0.5, tile as f64 * h + uv.y * (h - 1.0)];
    let b = bilinear(texels, MAP[0], MAP[1] * tiles, at);
    // φ moves by angle / sin θ, θ by angle; u = φ/2π, v = θ/π.
    let sin_t = (1.0 - d.normalize().y.powi(2)).max(0.0).sqrt();
    let ex = MAP[0] as f64 * angle / (2.0 * PI * sin_t.max(1e-9));
    let ey = (h - 1.0) * angle / PI;
    let bound = lookup_bound(&b, ex, ey);
    (b, bound)
}

/// The cap term's f32 error: its inputs (n·l from an f32 normalize and
/// dot, within 2^-21) move it by at most Ω / cos α per unit of cos θ
/// (∫_cap max(n·l, 0) changes by at most Ω per radian of n, and the
/// horizon cuts the cap only where sin θ ≥ cos α); its f32 evaluation
/// rounds each term of the closed form by at most 64 ulp (2^-18, the
/// transcendentals' budget as in ANGLE) of the terms' magnitudes.
fn cap_bound(cos_theta: f64, alpha: f64) -> f64 {
    let sin2 = alpha.sin().powi(2);
    let omega = 2.0 * PI * (1.0 - alpha.cos());
    let theta = cos_theta.clamp(-1.0, 1.0).acos();
    let terms = if theta <= PI / 2.0 - alpha {
        PI * sin2 * cos_theta.abs()
    } else if theta >= PI / 2.0 + alpha {
        0.0
    } else {
        let sin_t = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
        let x = (1.0 / sin2 - 1.0).max(0.0).sqrt();
        let y = (-x * cos_theta / sin_t.max(1e-300)).clamp(-1.0, 1.0);
        let s = sin_t * (1.0 - y * y).max(0.0).sqrt();
        sin2 * ((cos_theta * y.acos()).abs() + x * s) + (s / x).atan()
    };
    omega / alpha.cos() * 2.0f64.powi(-21) + 2.0f64.powi(-18) * terms
}

/// What the twin says for a pixel: RGBA and, per channel, the bound.
fn twin(inp: &Inputs, method: Method, quantity: OutputQuantity, p: [u32; 2]) -> ([f64; 4], [f64; 3]) {
    let i = (p[1] * SIZE[0] + p[0]) as usize;
    let px = (SIZE[0] * SIZE[1]) as usize;
    if inp.depth[i] >= 1.0 {
        return background(&inp.env, ENV, &inp.view, SIZE, p);
    }
    let n4 = inp.normal[i];
    let n = DVec3::new(n4[0] as f64, n4[1] as f64, n4[2] as f64).normalize();
    let v = |j: u32| {
        let (tile, ch) = value_slot(j);
        inp.vis[tile as usize * px + i][ch] as f64 / 32767.0
    };
    let (mut e, mut bound, mut magnitude) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    let mut terms = 0.0;
    let mut add = |value: [f64; 3], b: [f64; 3], weight: f64| {
        for c in 0..3 {
            e[c] += weight * value[c];
            bound[c] += weight * b[c];
            magnitude[c] += (weight * value[c]).abs();
        }
        terms += 1.0;
    };
    match method {
        Method::Multi => {
            for s in 0..SECTORS {
                let (b, lb) = prefiltered(&inp.sector_maps, SECTORS, s, n, ANGLE);
                add(b.value, lb, v(s));
            }
            for (l, light) in inp.lights.iter().enumerate() {
                // The light as the table hands it to the shader (f32).
                let d = DVec3::from(light.direction).as_vec3().as_dvec3();
                let alpha = light.half_angle() as f32 as f64;
                let cos_theta = n.dot(d);
                let el = cap_irradiance(cos_theta, alpha);
                let eb = cap_bound(cos_theta, alpha);
                let rad = light.radiance.map(|r| r as f32 as f64);
                add(rad.map(|r| r * el), rad.map(|r| r * eb), v(SECTORS + l as u32));
            }
        }
        _ => {
            let t0 = inp.vis[i];
            let ao = if method == Method::None { 1.0 } else { t0[0] as f64 / 32767.0 };
            let (dir, angle) = match method {
                Method::BentNormal => (DVec3::new(t0[1] as f64, t0[2] as f64, t0[3] as f64), BENT_ANGLE),
                _ => (n, ANGLE),
            };
            let (b, lb) = prefiltered(&inp.classic, 1, 0, dir, angle);
            add(b.value, lb, ao);
        }
    }
    let scale: [f64; 3] = match quantity {
        OutputQuantity::Irradiance => [1.0 / PI; 3],
        OutputQuantity::Radiance => std::array::from_fn(|c| inp.albedo[i][c] as f64 / 255.0 / PI),
    };
    // The f32 sum rounds by up to (terms + 2)·2^-24 of the magnitudes it
    // adds (a product and an add per term, the unorm/snorm conversions),
    // and the final scaling by 3 more ulp.
    let value = std::array::from_fn(|c| if c == 3 { 1.0 } else { scale[c] * e[c] });
    let b = std::array::from_fn(|c| scale[c] * (bound[c] + (terms + 2.0) * EPS * magnitude[c]) + 3.0 * EPS * value[c]);
    (value, b)
}

#[test]
fn resolve_matches_its_f64_twin_at_every_pixel() {
    let _l = common::lock();
    let gpu = common::gpu();
    let inp = inputs();
    let runs = [
        (Method::Multi, OutputQuantity::Radiance),
        (Method::Multi, OutputQuantity::Irradiance),
        (Method::Ao, OutputQuantity::Radiance),
        (Method::BentNormal, OutputQuantity::Irradiance),
        (Method::None, OutputQuantity::Radiance),
    ];
    let mut clipped = 0;
    for (i, n) in inp.normal.iter().enumerate() {
        if inp.depth[i] >= 1.0 {
            continue;
        }
        let n = DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64).normalize();
        for l in &inp.lights {
            let c = n.dot(DVec3::from(l.direction));
            clipped += (c.abs() < l.half_angle().sin()) as usize;
        }
    }
    // The horizon-clipped branch of the cap must be exercised.
    assert!(clipped >= 100, "only {clipped} horizon-clipped light terms");
    for (method, quantity) in runs {
        let out = run(&gpu, &inp, method, quantity);
        common::assert_all_finite(&out);
        // Per class (geometry, background): worst |Δ|, worst share of its bound, largest bound.
        let mut stats = [[0.0f64; 3]; 2];
        let mut geometry = 0;
        for y in 0..SIZE[1] {
            for x in 0..SIZE[0] {
                let got = out[(y * SIZE[0] + x) as usize];
                let (want, bound) = twin(&inp, method, quantity, [x, y]);
                geometry += (want[3] == 1.0) as usize;
                assert_eq!(got[3] as f64, want[3], "{method:?} pixel ({x}, {y}): alpha");
                for c in 0..3 {
                    let d = (got[c] as f64 - want[c]).abs();
                    assert!(
                        d <= bound[c],
                        "{method:?}/{quantity:?} pixel ({x}, {y}) channel {c}: GPU {} vs twin {} (|Δ| {d:.3e} > bound {:.3e})",
                        got[c],
                        want[c],
                        bound[c]
                    );
                    let s = &mut stats[(want[3] == 0.0) as usize];
                    s[0] = s[0].max(d);
                    s[1] = s[1].max(d / bound[c]);
                    s[2] = s[2].max(bound[c]);
                }
            }
        }
        println!(
            "{method:?}/{quantity:?}: {geometry} geometry pixels (worst |GPU − twin|, worst share of \
             its bound, largest bound): geometry {:?}, background {:?}",
            stats[0].map(|v| format!("{v:.2e}")),
            stats[1].map(|v| format!("{v:.2e}"))
        );
        assert!(geometry >= 1000, "only {geometry} geometry pixels");
    }
    common::assert_no_validation_messages(&gpu);
}
