# A pull request that adds a run is checked by the code it is submitted to, never by its own.
#
# `pull_request_target` runs this file as the base branch has it, so a pull request cannot edit
# the check that judges it. Nothing from the pull request is installed, imported or run: the
# job checks out the base commit, installs that hintbench, and only then fetches the pull
# request's commits as git objects, which `hintbench check-submission` reads as data. It
# refuses any change but new cassettes/<run-id>/ folders and verifies each new run with the
# base's hintbench. A pull request that changes nothing under cassettes/ is a code change: the
# job says so and passes, and ci.yml's test job tests it. No secret is used and the token can
# only read.
name: submission
on:
  pull_request_target:
permissions:
  contents: read
jobs:
  check-submission:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
        with:
          ref: ${{ github.event.pull_request.base.sha }}
          fetch-depth: 0
          persist-credentials: false
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install the base commit's hintbench (the pinned constraints)
        run: python -m pip install --disable-pip-version-check -c constraints.txt .
      - name: Fetch the pull request's commits as data (no checkout)
        env:
          PR_NUMBER: ${{ github.event.pull_request.number }}
        run: git fetch --no-tags origin "+refs/pull/${PR_NUMBER}/head:refs/remotes/pr/head"
      - name: Check the submission with the base's code
        env:
          BASE_SHA: ${{ github.event.pull_request.base.sha }}
          HEAD_SHA: ${{ github.event.pull_request.head.sha }}
        run: hintbench check-submission --base "$BASE_SHA" --head "$HEAD_SHA" --jobs 2
