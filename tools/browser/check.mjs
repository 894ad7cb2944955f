// Checks transfer-bench reports in headless Chromium (Debian's /usr/bin/chromium, or $CHROMIUM)
// at 1280 px: no failed resource load, no console or page error, every image decoded, no
// horizontal scrolling except inside code blocks, figure text no smaller than the page's small
// text, no overlapping labels in a figure, hover values on plotted points, the per-seed toggle.
// Saves a full-page screenshot of each report.
//
// Usage: node tools/browser/check.mjs OUT_DIR REPORT.html [REPORT.html ...]
// Prints one JSON line per report; exits 1 if any report has a problem.
import { chromium } from 'playwright-core';
import { mkdirSync } from 'node:fs';
import { basename, dirname, join, resolve } from 'node:path';

const [outDir, ...reports] = process.argv.slice(2);
if (!outDir || reports.length === 0) {
  console.error('usage: node tools/browser/check.mjs OUT_DIR REPORT.html...');
  process.exit(2);
}
mkdirSync(outDir, { recursive: true });
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  // The flags this machine's closed network needs (no background connections, no sandbox as root).
  args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync'],
});

let failed = false;
for (const report of reports) {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  const problems = [];
  page.on('console', (m) => { if (m.type() === 'error') problems.push(`console error: ${m.text()}`); });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  page.on('requestfailed', (r) => problems.push(`failed load: ${r.url()} (${r.failure()?.errorText})`));
  page.on('response', (r) => { if (r.status() >= 400) problems.push(`HTTP ${r.status()}: ${r.url()}`); });
  await page.goto('file://' + resolve(report), { waitUntil: 'load' });
  const found = await page.evaluate(() => {
    const p = [];
    for (const img of document.images) {
      if (!img.complete || img.naturalWidth === 0) p.push(`image not decoded: ${img.alt || img.src.slice(0, 60)}`);
    }
    const doc = document.documentElement;
    if (doc.scrollWidth > doc.clientWidth + 1) p.push(`the page scrolls horizontally: ${doc.scrollWidth} > ${doc.clientWidth}`);
    for (const el of document.querySelectorAll('body *')) {
      if (el.closest('pre') || el.closest('svg')) continue;
      if (el.scrollWidth > el.clientWidth + 1 && getComputedStyle(el).overflowX !== 'visible') {
        p.push(`<${el.tagName.toLowerCase()}> scrolls horizontally (${el.scrollWidth} > ${el.clientWidth}): ${el.textContent.slice(0, 60)}`);
      }
    }
    const caption = document.querySelector('figcaption');
    const small = caption ? parseFloat(getComputedStyle(caption).fontSize) : 12;
    let svgs = 0, titles = 0, texts = 0;
    for (const svg of document.querySelectorAll('figure svg')) {
      svgs += 1;
      const box = svg.getBoundingClientRect();
      const scale = box.width / svg.viewBox.baseVal.width;
      if (!(box.width > 0 && box.height > 0)) p.push(`figure not drawn: ${svg.closest('.fig')?.textContent.slice(0, 40)}`);
      for (const t of svg.querySelectorAll('text')) {
        texts += 1;
        const size = parseFloat(getComputedStyle(t).fontSize) * scale;
        if (size < small - 0.01) p.push(`figure text ${size.toFixed(1)} px < page small text ${small} px: "${t.textContent.slice(0, 40)}"`);
      }
      const boxes = [...svg.querySelectorAll('text.label, text.legend')].map((t) => [t, t.getBoundingClientRect()]);
      for (let i = 0; i < boxes.length; i++) {
        for (let j = i + 1; j < boxes.length; j++) {
          const [ta, a] = boxes[i], [tb, b] = boxes[j];
          if (a.left < b.right && b.left < a.right && a.top < b.bottom && b.top < a.bottom) {
            p.push(`labels overlap: "${ta.textContent}" and "${tb.textContent}"`);
          }
        }
      }
      titles += svg.querySelectorAll('circle > title').length;
    }
    if (svgs > 0 && titles === 0) p.push('no plotted point carries a hover title');
    return { problems: p, svgs, titles, texts, small };
  });
  problems.push(...found.problems);
  // The per-seed lines appear when their checkbox is ticked.
  const toggles = await page.$$('input.seeds');
  if (toggles.length > 0) {
    await toggles[0].check();
    const shown = await page.evaluate(() => {
      const seed = document.querySelector('input.seeds:checked + label + figure svg .seed');
      return seed ? getComputedStyle(seed).display : 'missing';
    });
    if (shown === 'none' || shown === 'missing') problems.push(`per-seed lines stay hidden after ticking the box (${shown})`);
    await toggles[0].uncheck();
  }
  // Named after the report's folder (or the one above, for folders named `results`).
  const folder = dirname(resolve(report));
  const name = basename(folder) === 'results' ? basename(dirname(folder)) : basename(folder);
  const shot = join(outDir, `${name}.png`);
  await page.screenshot({ path: shot, fullPage: true });
  console.log(JSON.stringify({ report, screenshot: shot, figures: found.svgs, hover_titles: found.titles, figure_texts: found.texts, small_text_px: found.small, seed_toggles: toggles.length, problems }));
  if (problems.length > 0) failed = true;
  await page.close();
}
await browser.close();
process.exit(failed ? 1 : 0);
