import { defineConfig } from "vitest/config";

// The built page ships inside the Python package (motes/_web), so that a
// user of `pip install` needs no node.
export default defineConfig({
  base: "./",
  build: {
    outDir: "../python/motes/_web",
    emptyOutDir: true,
    chunkSizeWarningLimit: 1000,
  },
  test: {
    include: ["tests/**/*.test.ts"],
  },
});
