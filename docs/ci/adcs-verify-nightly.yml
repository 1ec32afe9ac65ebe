# The adcs-verify gate, nightly and on every push: copy to .github/workflows/ of the repository
# that holds the scenarios (README "CI gates"). It fails closed: a crash (exit 3), bad input or
# a missing baseline (2), a failing or regressed requirement (1), or no scenario at all fails it.
# Record the baseline deliberately, and commit it:
#   adcs-verify scenarios/*.yaml --baseline ci/baseline.json --update-baseline
name: adcs-verify nightly

on:
  schedule:
    - cron: "17 3 * * *"   # 03:17 UTC
  push:
  workflow_dispatch:

jobs:
  gate:
    runs-on: ubuntu-latest
    timeout-minutes: 60
    steps:
      - uses: actions/checkout@v4
      - uses: actions/setup-python@v5
        with:
          python-version: "3.11"
      - name: Install adcs-verify
        run: pip install -e .   # or: pip install "adcs-verify @ git+<its repository>"
      - name: Kernel and result caches
        uses: actions/cache@v4
        with:
          path: ~/.cache/adcs-verify
          key: adcs-verify-${{ runner.os }}-${{ hashFiles('**/*.py', 'pyproject.toml') }}
          restore-keys: adcs-verify-${{ runner.os }}-
      - name: Verify against the baseline
        shell: bash   # -e -o pipefail: any non-zero exit fails the step
        run: |
          shopt -s nullglob
          scenarios=(scenarios/*.yaml)
          if [ "${#scenarios[@]}" -eq 0 ]; then
            echo "::error::no scenario matches scenarios/*.yaml"; exit 1
          fi
          # the nightly run flies everything afresh; pushes reuse cached results of unchanged runs
          adcs-verify "${scenarios[@]}" \
            --baseline ci/baseline.json --tolerances ci/tolerances.yaml \
            --out out --report out/report.html --tap out/results.tap \
            ${{ github.event_name == 'schedule' && '--no-cache' || '' }}
      - name: Publish the report, junit.xml, TAP and results.json
        if: always()
        uses: actions/upload-artifact@v4
        with:
          name: adcs-verify-${{ github.run_number }}
          path: out/
          if-no-files-found: error
