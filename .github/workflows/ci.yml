# Pull requests run the README's test command, which verifies every recorded run offline and
# runs the README's main command in a fresh environment, with the pull request's own code: that
# tests a code change. A submission (a pull request that adds cassettes/<run-id>/ folders) is
# judged by submission.yml instead, with the base branch's code. Pushes to main also build the
# site with the README's main command and publish it to GitHub Pages. Every step calls only the
# README's two commands, so running .ci/run locally proves what CI will do.
name: ci
on:
  pull_request:
  push:
    branches: [main]
permissions:
  contents: read
jobs:
  test:
    runs-on: ubuntu-latest
    # A generous bound from outside: no test has a wall-clock cap of its own (the chaos test
    # fails only when recording stalls), so a slow runner is slow, not failed.
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: The README's test command
        run: bash tools/test.sh
  site:
    if: github.event_name == 'push' && github.ref == 'refs/heads/main'
    needs: test
    runs-on: ubuntu-latest
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: The README's main command (verifies every run, builds _site/)
        run: bash tools/main.sh
      - uses: actions/upload-pages-artifact@v3
        with:
          path: _site
  publish:
    needs: site
    runs-on: ubuntu-latest
    permissions:
      pages: write
      id-token: write
    environment:
      name: github-pages
      url: ${{ steps.deployment.outputs.page_url }}
    steps:
      - id: deployment
        uses: actions/deploy-pages@v4
