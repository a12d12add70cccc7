# Run the twin's scenarios in CI: a JUnit report for the test tab, the run folders' pictures as an artifact.
# Copy to .github/workflows/twin.yml; docs/ci.md explains each step.
name: twin scenarios

on:
  push:
  pull_request:

jobs:
  scenarios:
    runs-on: ubuntu-latest
    timeout-minutes: 30
    steps:
      - uses: actions/checkout@v4

      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
          cache: pip

      - name: Install the twin
        run: pip install -e .

      - name: Check the scenarios (no run; bad input fails here in one line)
        run: twin check scenarios/default.toml scenarios/thesis/*.toml

      - name: Run the scenarios
        # One process for all (start-up is paid once); exit 1 when an expectation fails or a run stops early.
        # --no-record: the Rerun and MCAP recordings are large; the pictures and metrics are kept.
        run: >-
          twin run scenarios/default.toml scenarios/thesis/*.toml
          --out runs/ci --no-record --progress off --junit runs/ci/junit.xml

      - name: Publish the JUnit report
        if: always()
        uses: mikepenz/action-junit-report@v4
        with:
          report_paths: runs/ci/junit.xml
          detailed_summary: true

      - name: Upload the pictures and metrics
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: twin-runs
          path: |
            runs/ci/junit.xml
            runs/ci/*/summary.png
            runs/ci/*/spectra.png
            runs/ci/*/metrics.json
          if-no-files-found: warn
