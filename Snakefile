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


# ---- rare events (issue 13): subset simulation, `snakemake --cores 2 rare` -------------------------------
# A level's Markov chains start from the previous level's samples, so the levels of one sigma run in
# sequence: one job per (sigma, level), each reading the previous level's file; the sigma values run in
# parallel. The grid is static (max_levels jobs per sigma); a level after the stopping rule fired copies
# its predecessor without solver runs. See pipeline/rare_study.py.
RARE_LEVELS = CFG.rare_event.max_levels if CFG.rare_event is not None else 0
RARE_MC = [f for f in (f"{OUT}/sigma_{s}/chunk_{c}.nc" for s in SIGMAS for c in CHUNKS) if os.path.exists(f)]


rule rare:
    input:
        f"{OUT}/products/rare_events.nc",
        f"{OUT}/figures/rare_events.png",


rule rare_level:
    input:
        config=CONFIG,
        warm=f"{OUT}/.numba_warm",
        previous=lambda w: [] if int(w.l) == 0 else [f"{OUT}/rare/sigma_{w.s}/level_{int(w.l) - 1}.nc"],
    output:
        f"{OUT}/rare/sigma_{{s}}/level_{{l}}.nc",
    wildcard_constraints:
        s=r"\d+",
        l=r"\d+",
    params:
        previous=lambda w, input: f"--previous {input.previous[0]}" if input.previous else "",
    log:
        f"{OUT}/logs/rare_s{{s}}_l{{l}}.log",
    benchmark:
        f"{OUT}/benchmarks/rare_s{{s}}_l{{l}}.tsv"
    threads: 2  # a level is a sequence of batches; threads split each batch's lanes (bits unchanged)
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS={threads} hotspots rare-level {input.config} --sigma-index {wildcards.s} "
        "--level {wildcards.l} --threads {threads} {params.previous} -o {output} 2> {log}"


rule rare_product:
    input:
        config=CONFIG,
        levels=expand(f"{OUT}/rare/sigma_{{s}}/level_{RARE_LEVELS - 1}.nc", s=SIGMAS),
    output:
        f"{OUT}/products/rare_events.nc",
    log:
        f"{OUT}/logs/rare_product.log",
    conda:
        ENV
    shell:
        "hotspots rare-product {input.config} -o {output} {input.levels} 2> {log}"


rule rare_figure:
    input:
        config=CONFIG,
        product=f"{OUT}/products/rare_events.nc",
    output:
        f"{OUT}/figures/rare_events.png",
    params:
        mc=" ".join(RARE_MC),  # plain Monte Carlo chunk files, where they exist (not required)
    log:
        f"{OUT}/logs/rare_figure.log",
    conda:
        ENV
    shell:
        "hotspots rare-figure {input.config} --product {input.product} -o {output} --mc {params.mc} 2> {log}"
