import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { defineConfig } from 'vite';

// The API docs' assets (/docs, /redoc) from the npm packages, copied into the build's
// docs-assets/ so FastAPI serves them locally (app/routers/frontend.py): no CDN, works offline.
const DOCS_ASSETS = {
  'swagger-ui-bundle.js': 'swagger-ui-dist/swagger-ui-bundle.js',
  'swagger-ui-bundle.js.LICENSE.txt': 'swagger-ui-dist/swagger-ui-bundle.js.LICENSE.txt',
  'swagger-ui.css': 'swagger-ui-dist/swagger-ui.css',
  'favicon-32x32.png': 'swagger-ui-dist/favicon-32x32.png',
  'redoc.standalone.js': 'redoc/bundles/redoc.standalone.js',
  'redoc.standalone.js.LICENSE.txt': 'redoc/bundles/redoc.standalone.js.LICENSE.txt',
};

function docsAssets() {
  return {
    name: 'flexarm-docs-assets',
    apply: 'build',
    generateBundle() {
      for (const [name, spec] of Object.entries(DOCS_ASSETS)) {
        const source = readFileSync(fileURLToPath(new URL(`./node_modules/${spec}`, import.meta.url)));
        this.emitFile({ type: 'asset', fileName: `docs-assets/${name}`, source });
      }
    },
  };
}

// The dashboard is served by FastAPI: app/static/index.html at "/", assets under "/assets/".
export default defineConfig({
  base: '/',
  plugins: [docsAssets()],
  build: {
    outDir: '../app/static',
    emptyOutDir: true,
    assetsDir: 'assets',
    sourcemap: false,
    chunkSizeWarningLimit: 300,
  },
  server: {
    // `npm run dev` against a running `flexarm serve --port 8000`
    proxy: {
      '/api': { target: 'http://127.0.0.1:8000', ws: true },
      '/viser': { target: 'http://127.0.0.1:8000', ws: true },
      '/docs': 'http://127.0.0.1:8000',
      '/redoc': 'http://127.0.0.1:8000',
      '/docs-assets': 'http://127.0.0.1:8000',
      '/openapi.json': 'http://127.0.0.1:8000',
      '/healthz': 'http://127.0.0.1:8000',
    },
  },
  test: {
    include: ['test/**/*.test.js'],
    environment: 'node',
  },
});
