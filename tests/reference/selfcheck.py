"""The runner the reference self-checks share: `-k SUBSTR` picks checks by name, `--fixture DIR`
also checks a fixture directory; one PASS/FAIL line per check, exit code 1 on any failure."""
import time
import traceback


def run_checks(tests, argv, check_fixture_dir=None):
    """tests: [(name, function)] in order; check_fixture_dir(dir) runs with --fixture DIR."""
    sel = argv[argv.index("-k") + 1] if "-k" in argv else None
    fixture = argv[argv.index("--fixture") + 1] if "--fixture" in argv else None
    runs = [(name, fn) for name, fn in tests if not sel or sel in name]
    if fixture and check_fixture_dir:
        runs.append(("fixture " + fixture, lambda: check_fixture_dir(fixture)))
    failed = 0
    t0 = time.time()
    for name, fn in runs:
        t = time.time()
        try:
            fn()
            print("PASS %-40s %.1fs" % (name, time.time() - t))
        except Exception as e:  # noqa: BLE001
            failed += 1
            traceback.print_exc()
            print("FAIL %-40s %r" % (name, e))
    print("%d failed (%.1fs)" % (failed, time.time() - t0))
    return 1 if failed else 0
