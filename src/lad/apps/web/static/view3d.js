// A first-person 3-D view of what the wheelchair senses, in plain WebGL (no libraries).
//
// Every pair of neighbouring valid laser beams becomes a wall quad of fixed height between their endpoints,
// shaded darker with distance; the floor is a large quad with a procedural checker-and-grid texture (1 m
// squares) in the map frame; the camera sits at a seated person's eye height on the chair, looking along its
// heading. Map frame: x, y on the floor, z up (REP 103), metres and radians.
//
//   import { createFirstPersonView } from "./view3d.js";
//   const view = createFirstPersonView(canvas);
//   view.update({ ranges, angle_min: 0, angle_increment: 2 * Math.PI / ranges.length, range_max: 10,
//                 pose: [x, y, yaw] });
//
// `ranges` follows REP 117 (channel 0 straight ahead, counter-clockwise); readings that are not finite,
// not positive or beyond range_max are no walls. update() returns the number of wall quads drawn.

const WALL_HEIGHT = 2.0; // [m] taller than the eye, like the walls of a room
const EYE_HEIGHT = 1.2; // [m] a seated person's eyes
const EYE_FORWARD = 0.1; // [m] ahead of base_link
const FLOOR_HALF = 30.0; // [m] half the floor quad's side, centred on the chair
const SHADE_DISTANCE = 8.0; // [m] walls darken linearly to a quarter over this distance
const FOG_DISTANCE = 20.0; // [m] where everything has faded to the sky
const MAX_GAP = 0.6; // [m] neighbouring endpoints farther apart than this (and than 4 beam widths) leave a gap
const FOV_Y = (60 * Math.PI) / 180;

const VERTEX_SHADER = `
attribute vec3 a_position;
attribute vec2 a_uv;
attribute float a_shade;
uniform mat4 u_view_projection;
varying vec2 v_uv;
varying float v_shade;
varying float v_depth;
void main() {
  gl_Position = u_view_projection * vec4(a_position, 1.0);
  v_uv = a_uv;
  v_shade = a_shade;
  v_depth = gl_Position.w;
}`;

const FRAGMENT_SHADER = `
precision mediump float;
uniform sampler2D u_texture;
uniform bool u_textured;
uniform vec3 u_wall_colour;
uniform vec3 u_fog_colour;
uniform float u_fog_distance;
varying vec2 v_uv;
varying float v_shade;
varying float v_depth;
void main() {
  vec3 colour = u_textured ? texture2D(u_texture, v_uv).rgb : u_wall_colour * v_shade;
  float fog = clamp(v_depth / u_fog_distance, 0.0, 1.0);
  gl_FragColor = vec4(mix(colour, u_fog_colour, fog * fog), 1.0);
}`;

function compile(gl, type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    throw new Error(`view3d: shader does not compile: ${gl.getShaderInfoLog(shader)}`);
  }
  return shader;
}

function link(gl) {
  const program = gl.createProgram();
  gl.attachShader(program, compile(gl, gl.VERTEX_SHADER, VERTEX_SHADER));
  gl.attachShader(program, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT_SHADER));
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) {
    throw new Error(`view3d: program does not link: ${gl.getProgramInfoLog(program)}`);
  }
  return program;
}

// A 64 x 64 texture (a power of two, so it can repeat in WebGL 1): two shades of a checker with grid lines.
function floorTexture(gl) {
  const size = 64;
  const canvas = document.createElement("canvas");
  canvas.width = canvas.height = size;
  const ctx = canvas.getContext("2d");
  const half = size / 2;
  for (let i = 0; i < 2; i++) {
    for (let j = 0; j < 2; j++) {
      ctx.fillStyle = (i + j) % 2 ? "#b9b2a4" : "#d8d1c2";
      ctx.fillRect(i * half, j * half, half, half);
    }
  }
  ctx.strokeStyle = "#8a8478";
  ctx.lineWidth = 2;
  ctx.strokeRect(0, 0, size, size);
  ctx.beginPath();
  ctx.moveTo(half, 0); ctx.lineTo(half, size);
  ctx.moveTo(0, half); ctx.lineTo(size, half);
  ctx.lineWidth = 1;
  ctx.stroke();
  const texture = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, texture);
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA, gl.RGBA, gl.UNSIGNED_BYTE, canvas);
  gl.generateMipmap(gl.TEXTURE_2D);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.REPEAT);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.REPEAT);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR_MIPMAP_LINEAR);
  gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
  return texture;
}

// Column-major 4 x 4 matrices, as WebGL expects them.
function perspective(fovY, aspect, near, far) {
  const f = 1 / Math.tan(fovY / 2);
  const nf = 1 / (near - far);
  return new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) * nf, -1, 0, 0, 2 * far * near * nf, 0]);
}

function lookAt(eye, target, up) {
  const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
  const norm = (a) => { const l = Math.hypot(a[0], a[1], a[2]) || 1; return [a[0] / l, a[1] / l, a[2] / l]; };
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  const z = norm(sub(eye, target));
  const x = norm(cross(up, z));
  const y = cross(z, x);
  return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
    -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
}

function multiply(a, b) {
  const out = new Float32Array(16);
  for (let c = 0; c < 4; c++) {
    for (let r = 0; r < 4; r++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
      out[c * 4 + r] = s;
    }
  }
  return out;
}

// Interleaved vertices: x, y, z, u, v, shade (6 floats).
const STRIDE = 6;

function wallVertices(scan) {
  const { ranges, angle_min: angleMin, angle_increment: step, range_max: rangeMax, pose } = scan;
  const [px, py, yaw] = pose;
  const n = ranges.length;
  const valid = (r) => Number.isFinite(r) && r > 0 && r <= rangeMax;
  const ends = new Array(n);
  for (let i = 0; i < n; i++) {
    const r = ranges[i];
    if (!valid(r)) { ends[i] = null; continue; }
    const a = yaw + angleMin + i * step;
    ends[i] = [px + r * Math.cos(a), py + r * Math.sin(a), r];
  }
  // A full 360° scan wraps around: the last beam neighbours the first.
  const wraps = Math.abs(n * step - 2 * Math.PI) < 1e-3;
  const pairs = wraps ? n : n - 1;
  const out = new Float32Array(pairs * 6 * STRIDE);
  let k = 0;
  let quads = 0;
  for (let i = 0; i < pairs; i++) {
    const a = ends[i];
    const b = ends[(i + 1) % n];
    if (!a || !b) continue;
    const gap = Math.hypot(a[0] - b[0], a[1] - b[1]);
    if (gap > Math.max(MAX_GAP, 4 * step * Math.max(a[2], b[2]))) continue;
    const shadeA = Math.max(0.25, 1 - a[2] / SHADE_DISTANCE);
    const shadeB = Math.max(0.25, 1 - b[2] / SHADE_DISTANCE);
    const corners = [[a, 0, shadeA], [b, 0, shadeB], [b, WALL_HEIGHT, shadeB * 0.85],
      [a, 0, shadeA], [b, WALL_HEIGHT, shadeB * 0.85], [a, WALL_HEIGHT, shadeA * 0.85]];
    for (const [p, z, shade] of corners) {
      out[k++] = p[0]; out[k++] = p[1]; out[k++] = z; out[k++] = 0; out[k++] = 0; out[k++] = shade;
    }
    quads++;
  }
  return { vertices: out.subarray(0, k), quads };
}

function floorVertices(x, y) {
  const h = FLOOR_HALF;
  const corners = [[x - h, y - h], [x + h, y - h], [x + h, y + h], [x - h, y - h], [x + h, y + h], [x - h, y + h]];
  const out = new Float32Array(6 * STRIDE);
  let k = 0;
  for (const [cx, cy] of corners) {
    out[k++] = cx; out[k++] = cy; out[k++] = 0; out[k++] = cx; out[k++] = cy; out[k++] = 1;
  }
  return out;
}

/**
 * A first-person view on `canvas`.
 * @param {HTMLCanvasElement} canvas
 * @returns {{update: function(object): number, resize: function(): void}}
 */
export function createFirstPersonView(canvas) {
  const gl = canvas.getContext("webgl", { antialias: true, preserveDrawingBuffer: true });
  if (!gl) throw new Error("view3d: this browser has no WebGL");
  const program = link(gl);
  const loc = {
    position: gl.getAttribLocation(program, "a_position"),
    uv: gl.getAttribLocation(program, "a_uv"),
    shade: gl.getAttribLocation(program, "a_shade"),
    viewProjection: gl.getUniformLocation(program, "u_view_projection"),
    texture: gl.getUniformLocation(program, "u_texture"),
    textured: gl.getUniformLocation(program, "u_textured"),
    wallColour: gl.getUniformLocation(program, "u_wall_colour"),
    fogColour: gl.getUniformLocation(program, "u_fog_colour"),
    fogDistance: gl.getUniformLocation(program, "u_fog_distance"),
  };
  const texture = floorTexture(gl);
  const floorBuffer = gl.createBuffer();
  const wallBuffer = gl.createBuffer();
  const sky = [0.62, 0.74, 0.86];
  let last = null;

  function bind(buffer) {
    gl.bindBuffer(gl.ARRAY_BUFFER, buffer);
    const bytes = 4 * STRIDE;
    gl.enableVertexAttribArray(loc.position);
    gl.vertexAttribPointer(loc.position, 3, gl.FLOAT, false, bytes, 0);
    gl.enableVertexAttribArray(loc.uv);
    gl.vertexAttribPointer(loc.uv, 2, gl.FLOAT, false, bytes, 12);
    gl.enableVertexAttribArray(loc.shade);
    gl.vertexAttribPointer(loc.shade, 1, gl.FLOAT, false, bytes, 20);
  }

  function resize() {
    const ratio = window.devicePixelRatio || 1;
    const width = Math.max(1, Math.round((canvas.clientWidth || canvas.width) * ratio));
    const height = Math.max(1, Math.round((canvas.clientHeight || canvas.height) * ratio));
    if (canvas.width !== width || canvas.height !== height) {
      canvas.width = width;
      canvas.height = height;
    }
    gl.viewport(0, 0, canvas.width, canvas.height);
    if (last) draw(last);
  }

  function draw(scan) {
    const [x, y, yaw] = scan.pose;
    const eye = [x + EYE_FORWARD * Math.cos(yaw), y + EYE_FORWARD * Math.sin(yaw), EYE_HEIGHT];
    const target = [eye[0] + Math.cos(yaw), eye[1] + Math.sin(yaw), EYE_HEIGHT - 0.15];
    const far = Math.max(scan.range_max || 10, 5) * 1.5;
    const matrix = multiply(perspective(FOV_Y, canvas.width / canvas.height, 0.05, far), lookAt(eye, target, [0, 0, 1]));
    gl.clearColor(sky[0], sky[1], sky[2], 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.useProgram(program);
    gl.uniformMatrix4fv(loc.viewProjection, false, matrix);
    gl.uniform3fv(loc.wallColour, [0.78, 0.42, 0.3]);
    gl.uniform3fv(loc.fogColour, sky);
    gl.uniform1f(loc.fogDistance, Math.min(far, FOG_DISTANCE));
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, texture);
    gl.uniform1i(loc.texture, 0);
    // Floor first, then the walls on top of it.
    gl.bindBuffer(gl.ARRAY_BUFFER, floorBuffer);
    gl.bufferData(gl.ARRAY_BUFFER, floorVertices(x, y), gl.DYNAMIC_DRAW);
    bind(floorBuffer);
    gl.uniform1i(loc.textured, 1);
    gl.drawArrays(gl.TRIANGLES, 0, 6);
    const walls = wallVertices(scan);
    if (walls.quads) {
      gl.bindBuffer(gl.ARRAY_BUFFER, wallBuffer);
      gl.bufferData(gl.ARRAY_BUFFER, walls.vertices, gl.DYNAMIC_DRAW);
      bind(wallBuffer);
      gl.uniform1i(loc.textured, 0);
      gl.drawArrays(gl.TRIANGLES, 0, walls.quads * 6);
    }
    return walls.quads;
  }

  function update(scan) {
    if (!scan || !scan.ranges || !scan.pose) throw new Error("view3d.update needs {ranges, angle_min, angle_increment, range_max, pose}");
    last = scan;
    return draw(scan);
  }

  resize();
  return { update, resize };
}
