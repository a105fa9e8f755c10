// What the viewer's browser test and the screenshot script share: the service
// binary, started on a free port and stopped, and headless chromium.
//
// FM2COVER_BIN: the service binary (default: $CARGO_TARGET_DIR or target, then
// debug/fm2cover, then release/fm2cover). CHROMIUM: the browser (/usr/bin/chromium).

import { spawn } from 'node:child_process';
import { existsSync, readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { createInterface } from 'node:readline';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

export const root = resolve(dirname(fileURLToPath(import.meta.url)), '..', '..');

export function findBinary() {
  if (process.env.FM2COVER_BIN) {
    const bin = resolve(process.env.FM2COVER_BIN);
    if (!existsSync(bin)) throw new Error(`FM2COVER_BIN=${bin} does not exist`);
    return bin;
  }
  const targets = [process.env.CARGO_TARGET_DIR, join(root, 'target')].filter(Boolean);
  for (const t of targets) {
    for (const profile of ['debug', 'release']) {
      const candidate = resolve(root, t, profile, 'fm2cover');
      if (existsSync(candidate)) return candidate;
    }
  }
  throw new Error('no fm2cover binary: run `cargo build` (or set FM2COVER_BIN)');
}

/** Start the service on a free port; `ready` resolves with its base URL once it logs `serving`. */
export function startService(bin) {
  const child = spawn(bin, ['serve', '--addr', '127.0.0.1:0', '--log-format', 'json'], {
    env: { ...process.env, RUST_LOG: 'info' },
    stdio: ['ignore', 'ignore', 'pipe'],
  });
  const log = [];
  const ready = new Promise((ok, fail) => {
    const timer = setTimeout(() => fail(new Error(`the service did not start:\n${log.join('\n')}`)), 20_000);
    child.on('error', (e) => fail(new Error(`the service cannot start: ${e.message}`)));
    child.on('exit', (code) => fail(new Error(`the service exited (${code}):\n${log.join('\n')}`)));
    createInterface({ input: child.stderr }).on('line', (line) => {
      log.push(line);
      if (log.length > 200) log.shift();
      let entry;
      try { entry = JSON.parse(line); } catch { return; }
      const addr = entry.fields && entry.fields.addr;
      if (entry.fields && entry.fields.message === 'serving' && addr) {
        clearTimeout(timer);
        ok(`http://${addr}`);
      }
    });
  });
  return { child, ready, log };
}

export async function stopService(child) {
  if (child.pid === undefined || child.exitCode !== null) return child.exitCode;
  const exited = new Promise((ok) => child.once('exit', (code, signal) => ok(code ?? signal)));
  child.kill('SIGTERM');
  const timer = setTimeout(() => child.kill('SIGKILL'), 10_000);
  const code = await exited;
  clearTimeout(timer);
  return code;
}

/** Headless chromium with a profile of its own, at a fixed window size. */
export function launchBrowser(profile, viewport = { width: 1440, height: 900 }) {
  return chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
    ],
    viewport,
    deviceScaleFactor: 1,
  });
}

/**
 * With FM2COVER_VIEWER_DIR (e.g. src/api/viewer), the page's files come from that
 * directory instead of the binary: for working on the viewer without a rebuild.
 */
export async function viewerFromDisk(page, base) {
  const dir = process.env.FM2COVER_VIEWER_DIR;
  if (!dir) return false;
  const media = { html: 'text/html', js: 'text/javascript', css: 'text/css' };
  await page.route((url) => url.origin === base && (url.pathname === '/' || url.pathname.startsWith('/viewer/')), (route) => {
    const path = new URL(route.request().url()).pathname;
    const name = path === '/' ? 'index.html' : path.slice('/viewer/'.length);
    route.fulfill({ status: 200, contentType: media[name.split('.').pop()], body: readFileSync(join(resolve(root, dir), name)) });
  });
  return true;
}
