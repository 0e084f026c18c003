"""Reference for core/eval/metrics: scikit-learn's classification_report on the same predictions.

Usage: sklearn_report.py IN.txt OUT.json
IN.txt: one case per line, "y_true;y_pred" with space-separated integer labels.
OUT.json: a list of classification_report(output_dict=True, zero_division=0) dicts.
Exit code 3 when scikit-learn is not installed (the test skips).
"""
import json
import sys

try:
    from sklearn.metrics import classification_report
except ImportError:
    sys.exit(3)


def main():
    out = []
    with open(sys.argv[1]) as f:
        for line in f:
            if not line.strip():
                continue
            t, p = line.split(";")
            y_true = [int(v) for v in t.split()]
            y_pred = [int(v) for v in p.split()]
            out.append(classification_report(y_true, y_pred, output_dict=True, zero_division=0))
    with open(sys.argv[2], "w") as f:
        json.dump(out, f)


if __name__ == "__main__":
    main()
