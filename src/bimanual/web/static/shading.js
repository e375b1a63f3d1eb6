// The robot's material: the scene's diffuse light (a hemisphere and a sun) computed at the
// vertices and interpolated across each triangle (Gouraud shading), as three.js's Lambert
// material computes it at every pixel. Without a GPU (SwiftShader renders on the CPU) a pixel
// then costs a copy instead of the lighting and the colour space conversion: measured in
// headless chromium, 35 ms of CPU instead of 45 for a frame at 956 x 527, the same look on
// meshes this fine (no highlights to lose: the Lambert material has none).
import * as THREE from "three";

export const LIGHTS = {
  sky: 0xdfe8f0, ground: 0x202830, hemisphere: 2.2,   // three.HemisphereLight's arguments
  sun: 0xffffff, sunIntensity: 1.6, sunFrom: [-1.5, 1.0, 2.0],  // DirectionalLight, toward origin
};

const VERTEX = `
uniform vec3 sky, ground, sun, sunFrom, up;
varying vec3 shade;
vec3 toSrgb(vec3 c) {  // three.js's sRGBTransferOETF
  return mix(pow(c, vec3(0.41666)) * 1.055 - vec3(0.055), c * 12.92, vec3(lessThanEqual(c, vec3(0.0031308))));
}
void main() {
  vec3 n = normalize(normalMatrix * normal);
  vec3 l = normalize((viewMatrix * vec4(sunFrom, 0.0)).xyz);
  vec3 u = normalize((viewMatrix * vec4(up, 0.0)).xyz);
  vec3 irradiance = mix(ground, sky, 0.5 * dot(n, u) + 0.5) + sun * max(dot(n, l), 0.0);
  shade = toSrgb(clamp(color * irradiance / 3.14159265, 0.0, 1.0));
  gl_Position = projectionMatrix * modelViewMatrix * vec4(position, 1.0);
}`;

const FRAGMENT = `
varying vec3 shade;
void main() { gl_FragColor = vec4(shade, 1.0); }`;

// One material for every robot mesh (their colours are per vertex): lights as LIGHTS, in the
// world frame whose up is +z.
export function vertexLitMaterial(lights = LIGHTS) {
  const scaled = (hex, k) => new THREE.Color(hex).multiplyScalar(k);  // linear, as three's lights
  return new THREE.ShaderMaterial({
    vertexColors: true,
    uniforms: {
      sky: { value: scaled(lights.sky, lights.hemisphere) },
      ground: { value: scaled(lights.ground, lights.hemisphere) },
      sun: { value: scaled(lights.sun, lights.sunIntensity) },
      sunFrom: { value: new THREE.Vector3(...lights.sunFrom).normalize() },
      up: { value: new THREE.Vector3(0, 0, 1) },
    },
    vertexShader: VERTEX,
    fragmentShader: FRAGMENT,
  });
}
