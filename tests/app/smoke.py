"""What the app smoke checks share: each check prints ok or FAIL with its message, and the
script's exit status says whether any failed."""
import sys

failures = []


def check(condition, message):
    print(("ok   " if condition else "FAIL ") + message)
    if not condition:
        failures.append(message)


def finish():
    print("%d failure(s)" % len(failures))
    sys.exit(1 if failures else 0)
