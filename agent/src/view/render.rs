//! Pictures of the simulated scenes, drawn in software: the solids the simulator holds
//! ([`sim::Solid`]) as triangles, depth-tested, lit by a headlight and a light from above, seen from
//! MuJoCo's free camera. No GPU, no C: a frame is a few hundred thousand pixels and a few thousand
//! triangles, which one core fills in milliseconds.
//!
//! Besides the colours, each frame keeps a mask of what every pixel shows ([`SolidKind::mask_value`]),
//! as MuJoCo's segmentation rendering does, and its depth.

use sim::{Solid, SolidKind, TaskKind};
use std::collections::HashMap;

/// MuJoCo's free camera: it looks at `lookat` from `distance` away, turned `azimuth` degrees about the
/// vertical and `elevation` degrees up (negative: looking down), with a vertical field of view of
/// `fovy` degrees (`mjvCamera` and the model's `vis.global.fovy`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    /// The point looked at (m, world frame).
    pub lookat: [f32; 3],
    /// Distance from the point looked at (m).
    pub distance: f32,
    /// Degrees about the world's z axis; 90 looks along +y.
    pub azimuth: f32,
    /// Degrees above the horizontal; negative looks down.
    pub elevation: f32,
    /// Vertical field of view (degrees).
    pub fovy: f32,
}

impl Camera {
    /// gymnasium-robotics' default camera of the Fetch tasks (`DEFAULT_CAMERA_CONFIG` in
    /// `envs/fetch/fetch_env.py`) with MuJoCo's default field of view, 45 degrees.
    pub const FETCH: Camera =
        Camera { lookat: [1.3, 0.75, 0.55], distance: 2.5, azimuth: 132.0, elevation: -14.0, fovy: 45.0 };

    /// The half-cheetah's camera as Gymnasium's `HalfCheetah-v5` sets it up (its `default_camera_config`
    /// distance, 4 m, and MuJoCo's default azimuth, 90, and elevation, -45), looking at `lookat`: Gymnasium
    /// takes the median of the geoms' positions when it first renders ([`median_of`]).
    pub fn cheetah(lookat: [f32; 3]) -> Camera {
        Camera { lookat, distance: 4.0, azimuth: 90.0, elevation: -45.0, fovy: 45.0 }
    }

    /// The camera's position, its viewing direction, and its up and right directions (unit vectors).
    fn frame(&self) -> ([f32; 3], [f32; 3], [f32; 3], [f32; 3]) {
        let (az, el) = (self.azimuth.to_radians(), self.elevation.to_radians());
        let forward = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
        let up = [-el.sin() * az.cos(), -el.sin() * az.sin(), el.cos()];
        let right = cross(forward, up);
        let position = sub(self.lookat, scale(forward, self.distance));
        (position, forward, up, right)
    }

    /// A line naming what is wrong, if the camera cannot take a picture.
    pub fn validate(&self) -> Result<(), String> {
        if !(self.lookat.iter().all(|x| x.is_finite())) {
            return Err("camera lookat must be three finite numbers".into());
        }
        if !(self.distance > 0.0 && self.distance.is_finite()) {
            return Err(format!("camera distance must be positive, got {}", self.distance));
        }
        if !(self.azimuth.is_finite() && self.elevation.is_finite()) {
            return Err("camera azimuth and elevation must be finite".into());
        }
        if !(self.fovy > 0.0 && self.fovy < 180.0) {
            return Err(format!("camera fovy must be between 0 and 180 degrees, got {}", self.fovy));
        }
        Ok(())
    }
}

/// The colours of a scene's solids (linear 0-1 RGB).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Palette {
    /// The robot's parts.
    pub robot: [f32; 3],
    /// The object.
    pub object: [f32; 3],
    /// The table.
    pub table: [f32; 3],
    /// The floor's two checker squares.
    pub floor: [[f32; 3]; 2],
    /// The side of a checker square (m).
    pub checker: f32,
    /// The goal marker.
    pub goal: [f32; 3],
    /// What no solid covers.
    pub sky: [f32; 3],
}

impl Palette {
    /// The Fetch scenes as gymnasium-robotics shows them: a white robot and table, a black block, a red
    /// goal (MuJoCo's `target0` site), a dark floor under a green sky.
    pub const FETCH: Palette = Palette {
        robot: [0.80, 0.81, 0.84],
        object: [0.012, 0.012, 0.012],
        table: [0.83, 0.83, 0.83],
        floor: [[0.032, 0.032, 0.032], [0.032, 0.032, 0.032]],
        checker: 1.0,
        goal: [0.90, 0.01, 0.01],
        sky: [0.155, 0.672, 0.262],
    };

    /// The half-cheetah: MuJoCo's geom colour of `half_cheetah.xml` (`rgba="0.8 0.6 .4 1"`) on its
    /// black and pale green checkered floor, squares of 2/3 m (a 2 x 2 checker repeated 60 times over
    /// the 80 m plane).
    pub const CHEETAH: Palette = Palette {
        robot: [0.60, 0.32, 0.13],
        floor: [[0.716, 0.913, 0.753], [0.004, 0.004, 0.004]],
        checker: 2.0 / 3.0,
        ..Palette::FETCH
    };

    fn color(&self, kind: SolidKind) -> [f32; 3] {
        match kind {
            SolidKind::Robot => self.robot,
            SolidKind::Object => self.object,
            SolidKind::Table => self.table,
            SolidKind::Floor => self.floor[0],
            SolidKind::Goal => self.goal,
        }
    }
}

/// The camera and palette of a task in the state `solids`: the Fetch tasks', or the half-cheetah's
/// looking at the median of its solids' positions (which [`Renderer::render_task`] keeps from its first
/// picture, as Gymnasium's viewer does).
pub fn view_of(task: Option<TaskKind>, solids: &[Solid]) -> (Camera, Palette) {
    match task {
        Some(_) => (Camera::FETCH, Palette::FETCH),
        None => (Camera::cheetah(median_of(solids)), Palette::CHEETAH),
    }
}

/// Per axis, the median of the solids' positions (the floor's at the origin included), as Gymnasium's
/// `OffScreenViewer` takes `np.median(data.geom_xpos[:, i])` for the free camera's `lookat`.
pub fn median_of(solids: &[Solid]) -> [f32; 3] {
    let positions: Vec<[f32; 3]> = solids.iter().map(|s| s.transform().1).collect();
    std::array::from_fn(|axis| {
        let mut values: Vec<f32> = positions.iter().map(|p| p[axis]).collect();
        values.sort_by(f32::total_cmp);
        match values.len() {
            0 => 0.0,
            n if n % 2 == 1 => values[n / 2],
            n => (values[n / 2 - 1] + values[n / 2]) / 2.0,
        }
    })
}

/// One picture: RGB bytes row by row from the top left, what each pixel shows, and its depth.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// `height * width * 3` bytes, sRGB.
    pub rgb: Vec<u8>,
    /// Per pixel, [`SolidKind::mask_value`] of the solid it shows, 0 where none.
    pub mask: Vec<u8>,
    /// Per pixel, 1 over the distance along the viewing direction, 0 where no solid is: the depth test's
    /// own value ([`Frame::depth`]).
    inverse_depth: Vec<f32>,
}

impl Frame {
    /// The distance along the viewing direction (m) of pixel `(x, y)`; infinite where no solid is.
    pub fn depth(&self, x: usize, y: usize) -> f32 {
        let d = self.inverse_depth[y * self.width + x];
        if d > 0.0 { 1.0 / d } else { f32::INFINITY }
    }
}

/// The largest frame side, in pixels.
pub const MAX_SIDE: usize = 8192;

/// Nearest distance drawn (m): a triangle in front of the camera closer than this is cut there.
const NEAR: f32 = 0.01;

/// Draws scenes into frames of a fixed size, keeping each solid's triangulation between frames.
#[derive(Debug, Default)]
pub struct Renderer {
    width: usize,
    height: usize,
    meshes: HashMap<u32, sim::solids::SolidMesh>,
    /// Per pixel, the linear colour of the solid it shows.
    shade: Vec<[f32; 3]>,
    frame: Frame,
    /// The task's default camera, fixed at the first picture ([`Renderer::render_task`]).
    default_camera: Option<Camera>,
}

impl Renderer {
    /// A renderer of `width` x `height` frames; a line naming the size when it is 0 or over
    /// [`MAX_SIDE`].
    pub fn new(width: usize, height: usize) -> Result<Renderer, String> {
        for (name, side) in [("width", width), ("height", height)] {
            if !(1..=MAX_SIDE).contains(&side) {
                return Err(format!("{name} must be between 1 and {MAX_SIDE} pixels, got {side}"));
            }
        }
        Ok(Renderer { width, height, ..Renderer::default() })
    }

    /// The frame size, `(width, height)`.
    pub fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    /// The scene's `solids` from `camera`, coloured by `palette`; the frame's storage is reused by the
    /// next call.
    pub fn render(&mut self, solids: &[Solid], camera: &Camera, palette: &Palette) -> &Frame {
        let (w, h) = (self.width, self.height);
        let frame = &mut self.frame;
        (frame.width, frame.height) = (w, h);
        frame.inverse_depth.clear();
        frame.inverse_depth.resize(w * h, 0.0);
        frame.mask.clear();
        frame.mask.resize(w * h, 0);
        self.shade.clear();
        self.shade.resize(w * h, palette.sky);
        let view = View::new(camera, w, h);
        for solid in solids {
            match solid.half_space_normal() {
                Some((normal, offset)) => self.draw_half_space(&view, normal, offset, solid.kind, palette),
                None => self.draw_solid(&view, solid, palette),
            }
        }
        self.shade_floor(&view, solids, palette);
        self.frame.rgb.clear();
        self.frame.rgb.extend(self.shade.iter().flat_map(|c| c.map(to_srgb_byte)));
        &self.frame
    }

    /// The scene's `solids` of `task` (None: the half-cheetah) from `camera`, or from the task's default
    /// camera ([`view_of`]) when None, in the task's palette. The default camera is fixed at the first
    /// picture, as Gymnasium's viewer fixes its own.
    pub fn render_task(&mut self, task: Option<TaskKind>, solids: &[Solid], camera: Option<&Camera>) -> &Frame {
        let (first, palette) = view_of(task, solids);
        let camera = camera.copied().unwrap_or(*self.default_camera.get_or_insert(first));
        self.render(solids, &camera, &palette)
    }

    /// A solid's triangles, triangulated once per solid id.
    fn draw_solid(&mut self, view: &View, solid: &Solid, palette: &Palette) {
        let mesh = match self.meshes.remove(&solid.id) {
            Some(mesh) => mesh,
            None => match solid.mesh() {
                Some(mesh) => mesh,
                None => return,
            },
        };
        let (rotation, translation) = solid.transform();
        let world: Vec<[f32; 3]> = mesh
            .vertices
            .iter()
            .map(|&v| add(translation, [dot(rotation[0], v), dot(rotation[1], v), dot(rotation[2], v)]))
            .collect();
        let color = palette.color(solid.kind);
        for t in &mesh.triangles {
            let corners = t.map(|i| world[i as usize]);
            self.draw_triangle(view, corners, color, solid.kind);
        }
        self.meshes.insert(solid.id, mesh);
    }

    /// A half-space's boundary plane, as a square 100 m wide around the point looked at.
    fn draw_half_space(&mut self, view: &View, normal: [f32; 3], offset: f32, kind: SolidKind, palette: &Palette) {
        let n = normalize(normal);
        let centre = add(view.lookat, scale(n, offset - dot(n, view.lookat)));
        let seed = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let u = scale(normalize(cross(n, seed)), 50.0);
        let v = scale(normalize(cross(n, u)), 50.0);
        let corners = [sub(sub(centre, u), v), add(sub(centre, v), u), add(add(centre, u), v), add(sub(centre, u), v)];
        let color = palette.color(kind);
        self.draw_triangle(view, [corners[0], corners[1], corners[2]], color, kind);
        self.draw_triangle(view, [corners[0], corners[2], corners[3]], color, kind);
    }

    /// A world-space triangle: cut at the near plane, lit flat, depth-tested pixel by pixel.
    fn draw_triangle(&mut self, view: &View, corners: [[f32; 3]; 3], color: [f32; 3], kind: SolidKind) {
        let normal = cross(sub(corners[1], corners[0]), sub(corners[2], corners[0]));
        let length = dot(normal, normal).sqrt();
        if !(length > 0.0) {
            return;
        }
        let normal = scale(normal, 1.0 / length);
        // Two-sided: a headlight as MuJoCo's, and a light from above.
        let lit = 0.30 + 0.50 * dot(normal, view.forward).abs() + 0.20 * normal[2].abs();
        let shade = color.map(|c| c * lit);
        let camera = corners.map(|p| view.to_camera(p));
        let mut polygon = [[0.0f32; 3]; 4];
        let count = clip_near(&camera, &mut polygon);
        for k in 1..count.saturating_sub(1) {
            self.fill(view, [polygon[0], polygon[k], polygon[k + 1]], shade, kind);
        }
    }

    /// Fills a camera-space triangle in front of the near plane.
    fn fill(&mut self, view: &View, tri: [[f32; 3]; 3], shade: [f32; 3], kind: SolidKind) {
        let p = tri.map(|c| view.to_pixel(c));
        let area = edge(p[0], p[1], p[2]);
        if area.abs() < 1e-12 {
            return;
        }
        let (w, h) = (self.width as f32, self.height as f32);
        let x0 = p.iter().map(|q| q[0]).fold(f32::INFINITY, f32::min).floor().max(0.0) as usize;
        let x1 = p.iter().map(|q| q[0]).fold(f32::NEG_INFINITY, f32::max).ceil().min(w) as usize;
        let y0 = p.iter().map(|q| q[1]).fold(f32::INFINITY, f32::min).floor().max(0.0) as usize;
        let y1 = p.iter().map(|q| q[1]).fold(f32::NEG_INFINITY, f32::max).ceil().min(h) as usize;
        let inv_area = 1.0 / area;
        let inv_z = tri.map(|c| 1.0 / c[2]);
        let value = kind.mask_value();
        // The barycentric weights change by a constant step along a row.
        let (step0, step1) = (-(p[2][1] - p[1][1]) * inv_area, -(p[0][1] - p[2][1]) * inv_area);
        for y in y0..y1 {
            let q = [x0 as f32 + 0.5, y as f32 + 0.5];
            let mut b0 = edge(p[1], p[2], q) * inv_area;
            let mut b1 = edge(p[2], p[0], q) * inv_area;
            let row = y * self.width;
            for x in x0..x1 {
                let b2 = 1.0 - b0 - b1;
                if b0 >= 0.0 && b1 >= 0.0 && b2 >= 0.0 {
                    // 1 / z is linear in screen space.
                    let d = b0 * inv_z[0] + b1 * inv_z[1] + b2 * inv_z[2];
                    let i = row + x;
                    if d > self.frame.inverse_depth[i] {
                        self.frame.inverse_depth[i] = d;
                        self.frame.mask[i] = value;
                        self.shade[i] = shade;
                    }
                }
                b0 += step0;
                b1 += step1;
            }
        }
    }

    /// A checkerboard of [`Palette::checker`] squares on the floor's visible pixels, from where each
    /// pixel's ray meets the floor's top.
    fn shade_floor(&mut self, view: &View, solids: &[Solid], palette: &Palette) {
        let floor = SolidKind::Floor.mask_value();
        let Some(top) = solids.iter().find(|s| s.kind == SolidKind::Floor).map(|s| match s.half_space_normal() {
            Some((_, offset)) => offset,
            // The Fetch scenes' floor is a slab whose top is MuJoCo's floor plane, z = 0.
            None => 0.0,
        }) else {
            return;
        };
        // One colour draws no checkerboard (the Fetch scenes' floor).
        if palette.floor[0] == palette.floor[1] {
            return;
        }
        for y in 0..self.height {
            for x in 0..self.width {
                let i = y * self.width + x;
                if self.frame.mask[i] != floor {
                    continue;
                }
                let ray = view.ray(x as f32 + 0.5, y as f32 + 0.5);
                if ray[2].abs() < 1e-9 {
                    continue;
                }
                let t = (top - view.position[2]) / ray[2];
                let (px, py) = (view.position[0] + t * ray[0], view.position[1] + t * ray[1]);
                let (sx, sy) = ((px / palette.checker).floor() as i64, (py / palette.checker).floor() as i64);
                let square = (sx + sy).rem_euclid(2) as usize;
                let lit = self.shade[i][0] / palette.floor[0][0].max(1e-6);
                self.shade[i] = palette.floor[square].map(|c| c * lit);
            }
        }
    }
}

/// The camera's frame and projection for one frame size.
struct View {
    position: [f32; 3],
    forward: [f32; 3],
    up: [f32; 3],
    right: [f32; 3],
    lookat: [f32; 3],
    /// Pixels per unit of `x / z` and `y / z`, and the image centre.
    focal: f32,
    centre: [f32; 2],
}

impl View {
    fn new(camera: &Camera, width: usize, height: usize) -> View {
        let (position, forward, up, right) = camera.frame();
        let focal = height as f32 / 2.0 / (camera.fovy.to_radians() / 2.0).tan();
        View {
            position,
            forward,
            up,
            right,
            lookat: camera.lookat,
            focal,
            centre: [width as f32 / 2.0, height as f32 / 2.0],
        }
    }

    /// A world point in the camera's frame: right, up, and depth along the viewing direction.
    fn to_camera(&self, p: [f32; 3]) -> [f32; 3] {
        let d = sub(p, self.position);
        [dot(d, self.right), dot(d, self.up), dot(d, self.forward)]
    }

    /// A camera-space point in front of the camera on the image, in pixels from the top left.
    fn to_pixel(&self, c: [f32; 3]) -> [f32; 2] {
        [self.centre[0] + self.focal * c[0] / c[2], self.centre[1] - self.focal * c[1] / c[2]]
    }

    /// The world direction through pixel position `(x, y)`.
    fn ray(&self, x: f32, y: f32) -> [f32; 3] {
        let (u, v) = ((x - self.centre[0]) / self.focal, (self.centre[1] - y) / self.focal);
        add(self.forward, add(scale(self.right, u), scale(self.up, v)))
    }
}

/// The part of a camera-space triangle in front of the near plane, as a convex polygon of 0, 3 or 4
/// corners in `out`; returns the count.
fn clip_near(tri: &[[f32; 3]; 3], out: &mut [[f32; 3]; 4]) -> usize {
    let mut count = 0;
    for k in 0..3 {
        let (a, b) = (tri[k], tri[(k + 1) % 3]);
        let (a_in, b_in) = (a[2] >= NEAR, b[2] >= NEAR);
        if a_in {
            out[count] = a;
            count += 1;
        }
        if a_in != b_in {
            let t = (NEAR - a[2]) / (b[2] - a[2]);
            out[count] = add(a, scale(sub(b, a), t));
            count += 1;
        }
    }
    count
}

/// Twice the signed area of the triangle `a, b, c` in pixels.
fn edge(a: [f32; 2], b: [f32; 2], c: [f32; 2]) -> f32 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// Steps of the linear-to-sRGB table: finer than a byte's steps everywhere but in the darkest shades.
const SRGB_STEPS: usize = 4096;

/// A linear 0-1 intensity as an sRGB byte, from a table computed once.
fn to_srgb_byte(c: f32) -> u8 {
    static TABLE: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    let table = TABLE.get_or_init(|| {
        (0..SRGB_STEPS)
            .map(|i| {
                let c = i as f32 / (SRGB_STEPS - 1) as f32;
                let s = if c <= 0.003_130_8 { 12.92 * c } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
                (s * 255.0 + 0.5) as u8
            })
            .collect()
    });
    table[(c.clamp(0.0, 1.0) * (SRGB_STEPS - 1) as f32 + 0.5) as usize]
}

fn add(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn scale(a: [f32; 3], s: f32) -> [f32; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn normalize(a: [f32; 3]) -> [f32; 3] {
    scale(a, 1.0 / dot(a, a).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;
    use sim::{Env, FetchEnv, HalfCheetahEnv};

    /// The pixel `p` projects to, as the renderer's own projection gives it.
    fn pixel_of(camera: &Camera, width: usize, height: usize, p: [f32; 3]) -> (usize, usize) {
        let view = View::new(camera, width, height);
        let q = view.to_pixel(view.to_camera(p));
        (q[0] as usize, q[1] as usize)
    }

    #[test]
    fn the_block_the_goal_and_the_arm_are_where_the_camera_sees_them() {
        let mut env = FetchEnv::new(TaskKind::PickAndPlace);
        let obs = env.reset(Some(3));
        let solids = env.solids();
        let (camera, palette) = view_of(Some(TaskKind::PickAndPlace), &solids);
        let mut renderer = Renderer::new(480, 480).unwrap();
        let frame = renderer.render(&solids, &camera, &palette);
        assert_eq!(frame.rgb.len(), 480 * 480 * 3);
        let at = |p: [f32; 3]| {
            let (x, y) = pixel_of(&camera, 480, 480, p);
            frame.mask[y * 480 + x]
        };
        let [bx, by, bz] = obs.achieved_goal;
        assert_eq!(at([bx, by, bz]), SolidKind::Object.mask_value(), "the block's centre shows the block");
        let count = |kind: SolidKind| frame.mask.iter().filter(|&&m| m == kind.mask_value()).count();
        assert!(count(SolidKind::Robot) > 10_000, "the robot covers a good part of the picture");
        assert!(count(SolidKind::Table) > 10_000);
        assert!(count(SolidKind::Goal) > 10, "the goal marker shows");
        // Depth is the distance along the viewing direction: the block's centre is about as far as the
        // point looked at, which is 2.5 m away.
        let (x, y) = pixel_of(&camera, 480, 480, [bx, by, bz]);
        assert!((frame.depth(x, y) - 2.5).abs() < 0.5, "{}", frame.depth(x, y));
    }

    #[test]
    fn a_step_moves_the_picture_and_the_same_state_gives_the_same_picture() {
        let mut env = FetchEnv::new(TaskKind::Push);
        env.reset(Some(1));
        let mut renderer = Renderer::new(64, 48).unwrap();
        let draw = |env: &FetchEnv, renderer: &mut Renderer| {
            renderer.render_task(Some(TaskKind::Push), &env.solids(), None).clone()
        };
        let first = draw(&env, &mut renderer);
        assert_eq!(draw(&env, &mut renderer), first);
        for _ in 0..10 {
            env.step(&[1.0, 0.0, 0.0, 0.0]);
        }
        assert_ne!(draw(&env, &mut renderer).mask, first.mask, "the arm moved");
    }

    #[test]
    fn the_half_cheetah_stands_on_a_checkered_floor() {
        let mut env = HalfCheetahEnv::new();
        env.reset(Some(0));
        let solids = env.solids();
        let (camera, palette) = view_of(None, &solids);
        let mut renderer = Renderer::new(240, 240).unwrap();
        let frame = renderer.render(&solids, &camera, &palette);
        let count = |kind: SolidKind| frame.mask.iter().filter(|&&m| m == kind.mask_value()).count();
        assert!(count(SolidKind::Robot) > 500, "{}", count(SolidKind::Robot));
        assert!(count(SolidKind::Floor) > 20_000, "{}", count(SolidKind::Floor));
        let floor_colours: std::collections::HashSet<[u8; 3]> = (0..frame.mask.len())
            .filter(|&i| frame.mask[i] == SolidKind::Floor.mask_value())
            .map(|i| [frame.rgb[3 * i], frame.rgb[3 * i + 1], frame.rgb[3 * i + 2]])
            .collect();
        assert!(floor_colours.len() >= 2, "two checker colours");
    }

    #[test]
    fn the_half_cheetahs_default_camera_stays_where_the_first_picture_put_it() {
        let mut env = HalfCheetahEnv::new();
        env.reset(Some(0));
        let mut renderer = Renderer::new(96, 96).unwrap();
        let start = renderer.render_task(None, &env.solids(), None).mask.clone();
        for _ in 0..20 {
            env.step(&[1.0; 6]);
        }
        let kept = renderer.render_task(None, &env.solids(), None).mask.clone();
        let recentred = Renderer::new(96, 96).unwrap().render_task(None, &env.solids(), None).mask.clone();
        assert_ne!(kept, start, "the cheetah moved");
        assert_ne!(kept, recentred, "a new renderer looks at where the cheetah is now");
    }

    #[test]
    fn bad_sizes_and_cameras_are_named() {
        assert_eq!(Renderer::new(0, 10).unwrap_err(), "width must be between 1 and 8192 pixels, got 0");
        assert_eq!(Renderer::new(10, 9000).unwrap_err(), "height must be between 1 and 8192 pixels, got 9000");
        let camera = Camera { distance: -1.0, ..Camera::FETCH };
        assert_eq!(camera.validate().unwrap_err(), "camera distance must be positive, got -1");
        assert!(Camera::FETCH.validate().is_ok());
    }

    #[test]
    fn a_triangle_across_the_near_plane_is_cut_there() {
        let mut out = [[0.0; 3]; 4];
        assert_eq!(clip_near(&[[0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]], &mut out), 3);
        assert_eq!(clip_near(&[[0.0, 0.0, -1.0], [1.0, 0.0, -1.0], [0.0, 1.0, -1.0]], &mut out), 0);
        let count = clip_near(&[[0.0, 0.0, -1.0], [1.0, 0.0, 1.0], [0.0, 1.0, 1.0]], &mut out);
        assert_eq!(count, 4);
        assert!(out[..count].iter().all(|p| p[2] >= NEAR - 1e-6));
    }
}
