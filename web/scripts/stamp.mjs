// Records, next to the built page, the sha256 of every file of web/ it was
// built from (all but tests/, node_modules/ and dot files), one
// "<hex>  <path>" line each, sorted by path, line endings read as "\n".
// The page is committed (python/motes/_web) so that every install of the
// package has it without node; tests/test_web_page.py recomputes these
// hashes from web/ and fails when the page is older than its sources.
import { createHash } from "node:crypto";
import { readdirSync, readFileSync, writeFileSync } from "node:fs";
import { dirname, join, relative } from "node:path";
import { fileURLToPath } from "node:url";

const web = join(dirname(fileURLToPath(import.meta.url)), "..");
const out = join(web, "..", "python", "motes", "_web", "sources.sha256");
const SKIP = new Set(["node_modules", "tests"]);

function walk(dir) {
  const files = [];
  for (const entry of readdirSync(dir, { withFileTypes: true })) {
    if (entry.name.startsWith(".") || (dir === web && SKIP.has(entry.name))) continue;
    const path = join(dir, entry.name);
    if (entry.isDirectory()) files.push(...walk(path));
    else if (entry.isFile()) files.push(relative(web, path).split("\\").join("/"));
  }
  return files;
}

const files = walk(web).sort((a, b) => (a < b ? -1 : a > b ? 1 : 0));
const lines = files.map((file) => {
  const text = readFileSync(join(web, file)).toString("latin1").replaceAll("\r\n", "\n");
  return `${createHash("sha256").update(Buffer.from(text, "latin1")).digest("hex")}  ${file}`;
});
const head =
  "# sha256 of the files of web/ this page was built from: written by `npm run build`, " +
  "checked by tests/test_web_page.py\n";
writeFileSync(out, head + lines.join("\n") + "\n");
console.log(`${relative(process.cwd(), out)}: ${files.length} source files`);
