"""Keep a random sample of a cosmic-ray session's mutants, dropping the rest.

    python tests/mutation/sample.py SESSION.sqlite N SEED

A full session of controllers/ and lfmujoco/metrics.py is a few thousand mutants, hours
of test runs; a fixed random sample estimates the score (a binomial proportion: with
100 mutants its 95 % interval is about +-9 points).
"""

import random
import sqlite3
import sys


def main(db: str, n: int, seed: int) -> None:
    con = sqlite3.connect(db)
    ids = [row[0] for row in con.execute("select job_id from work_items order by job_id")]
    keep = set(random.Random(seed).sample(ids, min(n, len(ids))))
    drop = [(i,) for i in ids if i not in keep]
    con.executemany("delete from mutation_specs where job_id = ?", drop)
    con.executemany("delete from work_items where job_id = ?", drop)
    con.commit()
    print(f"{db}: kept {len(keep)} of {len(ids)} mutants (seed {seed})")


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]))
