// Loads glTF files into real three.js (GLTFLoader, AnimationMixer) in headless Chromium and
// prints what three.js made of them as one JSON line (see tests/threejs_probe.js for its fields).
// Usage: node tests/threejs.js NODE_MODULES_DIR CHROMIUM SPEC.json
//   SPEC.json: {"files": [{"path": "/abs/x.glb", "fps": 24, "frames": 12}, ...]}, and
//   "geometry": true for each mesh's vertices in the report
// NODE_MODULES_DIR holds the npm package `three`. The page and the files are served from a
// server on 127.0.0.1 (an ephemeral port) that this script starts and stops; Chromium runs with a
// temporary profile and is killed when the page has posted its report (or after the timeout,
// $SLIDECAST_TOOL_TIMEOUT_S or 300 s). Exit 2 with a message on stderr when anything fails.
'use strict';
const fs = require('fs');
const http = require('http');
const os = require('os');
const path = require('path');
const { spawn } = require('child_process');

const [modules, chromium, specFile] = process.argv.slice(2);
if (!modules || !chromium || !specFile) {
  console.error('usage: node threejs.js NODE_MODULES_DIR CHROMIUM SPEC.json');
  process.exit(2);
}
const spec = JSON.parse(fs.readFileSync(specFile, 'utf8'));
const threeDir = path.join(path.resolve(modules), 'three');
const probe = path.join(__dirname, 'threejs_probe.js');
const timeoutS = Number(process.env.SLIDECAST_TOOL_TIMEOUT_S || 300);

const page = `<!doctype html><html><head><meta charset="utf-8">
<script type="importmap">{"imports": {"three": "/three/build/three.module.js",
"three/addons/": "/three/examples/jsm/"}}</script>
<script type="module" src="/probe.js"></script></head><body></body></html>`;

const types = { '.js': 'text/javascript', '.html': 'text/html', '.glb': 'model/gltf-binary',
  '.gltf': 'model/gltf+json', '.bin': 'application/octet-stream', '.png': 'image/png',
  '.jpg': 'image/jpeg' };

let browser = null;
let profile = null;
let finished = false;
function finish(code, text) {
  if (finished) return;
  finished = true;
  let written = false;
  const done = () => {
    if (written) return;
    written = true;
    if (profile) {
      try {
        fs.rmSync(profile, { recursive: true, force: true, maxRetries: 5 });
      } catch (e) {
        // a leftover temporary profile is no failure of the test
      }
    }
    // exit only once the text is out: a pipe is written asynchronously
    const out = code === 0 ? process.stdout : process.stderr;
    out.write((code === 0 ? text : 'threejs.js: ' + text) + '\n', () => process.exit(code));
  };
  if (browser) {
    browser.removeAllListeners('exit');
    browser.once('exit', done);
    browser.kill('SIGKILL');
    setTimeout(done, 5000).unref();
  } else done();
}

function sendFile(res, file) {
  fs.readFile(file, (err, data) => {
    if (err) {
      res.writeHead(404);
      res.end();
      return;
    }
    res.writeHead(200, { 'Content-Type': types[path.extname(file)] || 'application/octet-stream' });
    res.end(data);
  });
}

const server = http.createServer((req, res) => {
  const url = decodeURIComponent(req.url.split('?')[0]);
  if (req.method === 'POST') {
    let body = '';
    req.on('data', (c) => { body += c; });
    req.on('end', () => {
      res.end('ok');
      if (url === '/result') finish(0, body);
      else finish(2, 'the page failed: ' + body);
    });
    return;
  }
  if (url === '/' || url === '/page.html') {
    res.writeHead(200, { 'Content-Type': 'text/html' });
    res.end(page);
  } else if (url === '/probe.js') {
    sendFile(res, probe);
  } else if (url === '/spec.json') {
    const files = spec.files.map((f, k) => ({ ...f, url: `/files/${k}/${path.basename(f.path)}` }));
    res.writeHead(200, { 'Content-Type': 'application/json' });
    res.end(JSON.stringify({ files, geometry: spec.geometry === true }));
  } else if (url.startsWith('/three/')) {
    const file = path.join(threeDir, path.normalize(url.slice('/three/'.length)));
    if (!file.startsWith(threeDir)) {
      res.writeHead(403);
      res.end();
    } else sendFile(res, file);
  } else if (url.startsWith('/files/')) {
    // /files/K/NAME: the file K of the spec, or a resource NAME beside it (a .gltf's .bin, images)
    const [k, ...rest] = url.slice('/files/'.length).split('/');
    const f = spec.files[Number(k)];
    if (!f) {
      res.writeHead(404);
      res.end();
    } else sendFile(res, path.join(path.dirname(f.path), rest.join('/')));
  } else {
    res.writeHead(404);
    res.end();
  }
});

server.listen(0, '127.0.0.1', () => {
  const port = server.address().port;
  profile = fs.mkdtempSync(path.join(os.tmpdir(), 'slidecast-chromium-'));
  browser = spawn(chromium, [
    '--headless', '--no-sandbox', '--use-angle=swiftshader', '--disable-dev-shm-usage',
    '--no-first-run', '--no-default-browser-check', '--disable-extensions',
    `--user-data-dir=${profile}`, `http://127.0.0.1:${port}/page.html`,
  ], { stdio: ['ignore', 'ignore', 'pipe'] });
  let stderr = '';
  browser.stderr.on('data', (c) => { stderr = (stderr + c).slice(-4000); });
  browser.on('error', (e) => finish(2, `cannot start ${chromium}: ${e}`));
  browser.on('exit', (code) => {
    browser = null;
    finish(2, `chromium exited (${code}) before the page reported:\n${stderr}`);
  });
  setTimeout(() => finish(2, `no report after ${timeoutS} s:\n${stderr}`), timeoutS * 1000);
});
