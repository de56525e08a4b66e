// The page module tests/threejs.js serves: loads each file of /spec.json with three.js's own
// GLTFLoader, plays its animation `bake` with an AnimationMixer seeked to exactly i / fps for
// every frame i, and posts one JSON report to /result (an error to /error):
//
// {"files": [{
//   "nodes": [{"name": three.js's name, "slidecast": userData.name, "type": "Mesh" | ...,
//              "by_name": getObjectByName(slidecast name) finds it,
//              "by_slidecast_name": objectBySlidecastName (README) finds it,
//              "morph_targets": count}],
//   "tracks": [{"track": name, "property": ..., "node": slidecast name of the node it animates}],
//   "duration": the clip's duration (s) or null,
//   "frames": [{"visible": slidecast names of the meshes whose world scale is not 0,
//               "morph": {slidecast name: {"target": index of the largest weight, "weight": it,
//                         "error": max distance of the morphed vertices from that target's,
//                         "step": max distance between that target and its neighbour}}}]
// }]}
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';

// The README's lookup: GLTFLoader strips `:` and `/` from node names (PropertyBinding's
// sanitizeNodeName) and keeps the glTF's own name in userData.name.
function objectBySlidecastName(root, name) {
  let found;
  root.traverse((o) => {
    if (found === undefined && o.userData.name === name) found = o;
  });
  return found;
}

// The animation tracks of an object: a track is named "<three.js node name>.<property>".
function tracksOf(clip, object) {
  return clip.tracks.filter((t) => THREE.PropertyBinding.parseTrackName(t.name).nodeName === object.name);
}

function nodes(scene) {
  const out = [];
  scene.traverse((o) => {
    if (o.userData.name === undefined) return;
    out.push({
      name: o.name,
      slidecast: o.userData.name,
      type: o.type,
      by_name: scene.getObjectByName(o.userData.name) === o,
      by_slidecast_name: objectBySlidecastName(scene, o.userData.name) === o,
      morph_targets: o.morphTargetInfluences ? o.morphTargetInfluences.length : 0,
    });
  });
  return out;
}

function tracks(scene, clip) {
  if (!clip) return [];
  const out = [];
  scene.traverse((o) => {
    if (o.userData.name === undefined) return;
    for (const t of tracksOf(clip, o)) {
      const p = THREE.PropertyBinding.parseTrackName(t.name);
      out.push({ track: t.name, property: p.propertyName, node: o.userData.name });
    }
  });
  return out;
}

// Largest distance between the morphed vertices and morph target k's, and between target k and
// its neighbour (k - 1, or k + 1 for the first), for a mesh with relative morph targets.
function morphState(mesh) {
  const w = mesh.morphTargetInfluences;
  const deltas = mesh.geometry.morphAttributes.position;
  let k = 0;
  for (let j = 1; j < w.length; j++) if (w[j] > w[k]) k = j;
  const nb = k > 0 ? k - 1 : Math.min(1, w.length - 1);
  let error = 0;
  let step = 0;
  const n = deltas[k].count;
  for (let v = 0; v < n; v++) {
    for (let c = 0; c < 3; c++) {
      let morphed = 0;
      for (let j = 0; j < w.length; j++) if (w[j] !== 0) morphed += w[j] * deltas[j].getComponent(v, c);
      const dk = deltas[k].getComponent(v, c);
      error = Math.max(error, Math.abs(morphed - dk));
      step = Math.max(step, Math.abs(dk - deltas[nb].getComponent(v, c)));
    }
  }
  return { target: k, weight: w[k], error, step };
}

function frames(scene, clip, fps, count) {
  if (!clip) return [];
  const mixer = new THREE.AnimationMixer(scene);
  const action = mixer.clipAction(clip);
  // LoopOnce + clamp: with the default LoopRepeat, a seek to exactly the clip's end wraps to 0.
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  const out = [];
  for (let i = 0; i < count; i++) {
    action.paused = false;
    action.enabled = true;
    mixer.setTime(i / fps);
    scene.updateMatrixWorld(true);
    const visible = [];
    const morph = {};
    scene.traverse((o) => {
      if (!o.isMesh || o.userData.name === undefined) return;
      // the world matrix's column lengths (Matrix4.decompose answers 1 for a singular matrix)
      const e = o.matrixWorld.elements;
      const cols = [0, 4, 8].map((k) => Math.hypot(e[k], e[k + 1], e[k + 2]));
      if (cols.every((c) => c !== 0)) visible.push(o.userData.name);
      if (o.morphTargetInfluences && o.morphTargetInfluences.length > 0) {
        morph[o.userData.name] = morphState(o);
      }
    });
    out.push({ visible, morph });
  }
  return out;
}

// An attribute's values, flat, as three.js reads them (getComponent denormalizes).
function values(attribute) {
  if (!attribute) return [];
  const out = [];
  for (let i = 0; i < attribute.count; i++) {
    for (let c = 0; c < attribute.itemSize; c++) out.push(attribute.getComponent(i, c));
  }
  return out;
}

function geometry(scene) {
  scene.updateMatrixWorld(true);
  const out = {};
  scene.traverse((o) => {
    if (!o.isMesh || o.userData.name === undefined) return;
    const g = o.geometry;
    out[o.userData.name] = {
      matrix: Array.from(o.matrixWorld.elements),
      position: values(g.attributes.position),
      uv: values(g.attributes.uv),
      index: g.index ? Array.from(g.index.array) : [],
      morph: (g.morphAttributes.position || []).map(values),
    };
  });
  return out;
}

async function main() {
  const spec = await (await fetch('/spec.json')).json();
  const loader = new GLTFLoader();
  loader.setMeshoptDecoder(MeshoptDecoder);
  const files = [];
  for (const f of spec.files) {
    const gltf = await loader.loadAsync(f.url);
    const clip = gltf.animations.find((a) => a.name === 'bake');
    const shapes = spec.geometry ? geometry(gltf.scene) : {};
    files.push({
      geometry: shapes,
      nodes: nodes(gltf.scene),
      tracks: tracks(gltf.scene, clip),
      duration: clip ? clip.duration : null,
      frames: frames(gltf.scene, clip, f.fps, f.frames),
    });
  }
  return { three: THREE.REVISION, files };
}

main().then(
  (report) => fetch('/result', { method: 'POST', body: JSON.stringify(report) }),
  (e) => fetch('/error', { method: 'POST', body: String(e && e.stack ? e.stack : e) }),
);
