"""Reproduce Liu & Zhang (2013), Section 5.1, from Python: Figs. 3-4 and Table 1 in out/paper/.

Run: python examples/reproduce_paper.py   (same as `ftnn paper`)
"""

from ftnn import paper

run = paper.run_paper(("nnftc", "fidc"))
files = paper.write_outputs(run, "out/paper")
rows = paper.table1(run.results)
print(paper.table1_markdown(rows))
print("NNFTC lower than FIDC:", paper.ordering(rows))
print("wrote", *map(str, files.values()))
