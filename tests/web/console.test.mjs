// The web console in a real browser: `locoman run` (the paper's experiment's configuration, with a timeline without
// events, so that only the page switches modes) serves the page; chromium-headless-shell (software WebGL) loads it.
// Checked: the state arrives at >= 90 Hz without sequence gaps, the HUD shows the mode and the numbers of the
// state, the canvas is drawn (lit pixels by readPixels), the Walking button switches the simulation's mode (and it
// stayed standing before: the control case), a screenshot is kept (ARTIFACT_DIR/console.png).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const SRC = process.env.LOCOMAN_SOURCE_DIR;
const require = createRequire(path.join(SRC, 'tools/web/package.json'));
const { chromium } = require('playwright-core');

let server, browser, page, url, serverLog = '';
const work = fs.mkdtempSync(path.join(os.tmpdir(), 'locoman-console-'));

before(async () => {
  const timeline = path.join(work, 'standing.csv');
  fs.writeFileSync(timeline, 't,vx,vy,omega,event\n0.0,0,0,0,\n');
  server = spawn(process.env.LOCOMAN, ['run', path.join(SRC, 'problems/icub/pick_box.yaml'), '--out', path.join(work, 'run'),
    '--duration', '200', '--timeline', timeline, '--console-pace', '2', '--console', '127.0.0.1:0'],
    { cwd: SRC, stdio: ['ignore', 'pipe', 'pipe'] });
  server.stderr.on('data', (d) => { serverLog += d; });
  url = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('no "console: listening" line in 120 s: ' + serverLog)), 120000);
    server.stdout.on('data', (d) => {
      serverLog += d;
      const m = /console: listening on (http:\/\/[0-9.:]+\/)/.exec(serverLog);
      if (m) { clearTimeout(timer); resolve(m[1]); }
    });
    server.on('exit', (code) => reject(new Error(`locoman exited (${code}): ${serverLog}`)));
  });
  browser = await chromium.launch({ executablePath: process.env.CHROMIUM,
                                    args: ['--enable-unsafe-swiftshader', '--disable-dev-shm-usage'] });
  page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  page.on('pageerror', (e) => { serverLog += `\n[page error] ${e}`; });
  await page.goto(url + '?fps=3');  // render at most 3 fps: software WebGL shares the CPU with the simulation
  await page.waitForFunction(() => window.__stats && window.__stats.scene && window.__stats.count > 10, null,
                             { timeout: 60000 });
});

after(async () => {
  if (browser) await browser.close();
  if (server) server.kill('SIGTERM');
});

test('the state arrives at 90 Hz or more without sequence gaps', async () => {
  const a = await page.evaluate(() => ({ n: __stats.count, gaps: __stats.gaps, t: performance.now() }));
  await new Promise((r) => setTimeout(r, 5000));  // long enough that a late page at either end counts little
  const b = await page.evaluate(() => ({ n: __stats.count, gaps: __stats.gaps, t: performance.now() }));
  const rate = (b.n - a.n) / ((b.t - a.t) / 1000);
  console.log(`rate ${rate.toFixed(1)} Hz over ${((b.t - a.t) / 1000).toFixed(2)} s, gaps ${b.gaps}`);
  assert.ok(rate >= 90, `rate ${rate} Hz`);
  assert.equal(b.gaps, 0);
});

test('the HUD shows the mode and the numbers of the state', async () => {
  // Freeze a state and the DOM drawn from it in one evaluation (the HUD is redrawn at each render).
  const r = await page.evaluate(() => new Promise((resolve) => {
    requestAnimationFrame(() => setTimeout(() => resolve({
      mode: document.getElementById('mode').textContent,
      t: document.getElementById('t').textContent,
      com: document.getElementById('com').textContent,
      scene: window.__scene,
    }), 300));
  }));
  assert.equal(r.mode, 'standing');
  assert.ok(Number(r.t) > 0, r.t);
  const com = r.com.split(/\s+/).slice(0, 3).map(Number);
  assert.ok(com.every(Number.isFinite), r.com);
  assert.ok(com[2] > 0.3 && com[2] < 0.7, `CoM height ${com[2]} m`);  // iCub's CoM stands about 0.5 m high
  assert.ok(r.scene.shapes > 20 && r.scene.objects >= 1, JSON.stringify(r.scene));
  const xr = await page.textContent('#xr');
  assert.ok(/VR/.test(xr), xr);
});

test('the canvas is drawn (lit pixels) and a screenshot is kept', async () => {
  await page.waitForTimeout(500);
  const lit = await page.evaluate(() => window.__countLit());
  console.log(`lit ${lit.lit} of ${lit.total} pixels, renderer ${lit.renderer}`);
  assert.ok(lit.lit > 0.02 * lit.total, JSON.stringify(lit));
  await page.screenshot({ path: path.join(process.env.ARTIFACT_DIR, 'console.png') });
});

test('the Walking button switches the mode in the simulation', async () => {
  // The control case: without a press, the run stays standing (its timeline has no events).
  await page.waitForTimeout(1000);
  assert.equal(await page.evaluate(() => __stats.lastState.mode), 'standing');
  await page.click('button[data-event="mode:walking"]');
  await page.waitForFunction(() => window.__stats.lastState.mode === 'walking', null, { timeout: 20000 });
  await page.waitForFunction(() => document.getElementById('mode').textContent === 'walking', null, { timeout: 20000 });
  const acks = await page.evaluate(() => __stats.acks);
  assert.ok(acks.length >= 1 && acks[acks.length - 1].ok, JSON.stringify(acks));
  await page.screenshot({ path: path.join(process.env.ARTIFACT_DIR, 'console_walking.png') });
});
