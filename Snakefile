# hotspots workflow: sigma sweep x realization chunks -> per-sigma products -> summary -> figures.
# Wiring only; every rule calls a `hotspots` verb.  Default study: configs/paper.yaml.
#   snakemake --cores 2                                   # the paper study
#   snakemake --cores 2 --configfile configs/quick.yaml   # another study
#   snakemake --cores 2 --config 'set=["grid.cells=400"]' # dotted overrides, like `hotspots -s`
import os

from pipeline.workflow import FIGURES, resolve

CFG, CONFIG = resolve(config)
OUT = f"results/{CFG.study}"
SIGMAS = range(len(CFG.porosity.sigma))
CHUNKS = range(CFG.n_chunks())


ENV = "pipeline/envs/hotspots.yaml"


report: "pipeline/report/workflow.rst"


rule all:
    input:
        f"{OUT}/products/summary.nc",
        expand(f"{OUT}/figures/{{name}}", name=FIGURES),


rule warmup:
    input:
        CONFIG,
    output:
        f"{OUT}/.numba_warm",
    log:
        f"{OUT}/logs/warmup.log",
    threads: 2
    conda:
        ENV
    shell:
        "hotspots warmup {input} --jobs {threads} -o {output} 2> {log}"


rule chunk:
    input:
        config=CONFIG,
        warm=f"{OUT}/.numba_warm",
    output:
        f"{OUT}/sigma_{{s}}/chunk_{{c}}.nc",
    log:
        f"{OUT}/logs/chunk_s{{s}}_c{{c}}.log",
    benchmark:
        f"{OUT}/benchmarks/chunk_s{{s}}_c{{c}}.tsv"
    threads: 1
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS=1 hotspots run-chunk {input.config} --sigma-index {wildcards.s} --chunk {wildcards.c} "
        "-o {output} 2> {log}"


rule reduce:
    input:
        config=CONFIG,
        chunks=lambda w: expand(f"{OUT}/sigma_{w.s}/chunk_{{c}}.nc", c=CHUNKS),
    output:
        f"{OUT}/products/sigma_{{s}}.nc",
    log:
        f"{OUT}/logs/reduce_s{{s}}.log",
    benchmark:
        f"{OUT}/benchmarks/reduce_s{{s}}.tsv"
    conda:
        ENV
    shell:
        "hotspots reduce {input.config} --sigma-index {wildcards.s} -o {output} {input.chunks} 2> {log}"


rule summarize:
    input:
        config=CONFIG,
        products=expand(f"{OUT}/products/sigma_{{s}}.nc", s=SIGMAS),
    output:
        f"{OUT}/products/summary.nc",
    log:
        f"{OUT}/logs/summarize.log",
    conda:
        ENV
    shell:
        "hotspots summarize {input.config} -o {output} {input.products} 2> {log}"


rule figures:
    input:
        config=CONFIG,
        summary=f"{OUT}/products/summary.nc",
        products=expand(f"{OUT}/products/sigma_{{s}}.nc", s=SIGMAS),
    output:
        [report(f"{OUT}/figures/{name}", category="Figures", caption="pipeline/report/figure.rst") for name in FIGURES],
    log:
        f"{OUT}/logs/figures.log",
    params:
        out_dir=lambda w, output: os.path.dirname(output[0]),
    conda:
        ENV
    shell:
        "hotspots figures {input.config} --out-dir {params.out_dir} --summary {input.summary} {input.products} 2> {log}"


# Mesh-convergence study (issue 11, docs/finite_rate.md): `snakemake --cores 2 convergence`.  Its own study
# file, independent of the study selected above; outputs under results/convergence/.
CONVERGENCE = "configs/convergence.yaml"


rule convergence:
    input:
        CONVERGENCE,
    output:
        nc="results/convergence/products/convergence.nc",
        fig=report("results/convergence/figures/convergence.png", category="Convergence"),
    log:
        "results/convergence/logs/convergence.log",
    benchmark:
        "results/convergence/benchmarks/convergence.tsv"
    threads: 2
    conda:
        ENV
    shell:
        "hotspots convergence {input} -o {output.nc} --figure {output.fig} --jobs {threads} 2> {log}"
