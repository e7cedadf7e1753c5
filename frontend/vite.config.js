import { defineConfig } from 'vite';

// The dashboard is served by FastAPI: app/static/index.html at "/", assets under "/assets/".
export default defineConfig({
  base: '/',
  build: {
    outDir: '../app/static',
    emptyOutDir: true,
    assetsDir: 'assets',
    sourcemap: false,
    chunkSizeWarningLimit: 300,
    // two pages: the dashboard and the instructor's class view (/instructor)
    rollupOptions: {
      input: { main: 'index.html', instructor: 'instructor.html' },
    },
  },
  server: {
    // `npm run dev` against a running `flexarm serve --port 8000`
    proxy: {
      '/api': { target: 'http://127.0.0.1:8000', ws: true },
      '/viser': { target: 'http://127.0.0.1:8000', ws: true },
      '/healthz': 'http://127.0.0.1:8000',
    },
  },
  test: {
    include: ['test/**/*.test.js'],
    environment: 'node',
  },
});
