# ---- rare events: subset simulation, `snakemake --cores 2 rare` -------------------------------
# A level's Markov chains start from the previous level's samples, so the levels of one sigma run in
# sequence: one job per (sigma, level), each reading the previous level's file; the sigma values run in
# parallel. The grid is static (max_levels jobs per sigma); a level after the stopping rule fired copies
# its predecessor without solver runs. See pipeline/rare/study.py.
# Rare-event studies run on a study without a sweep (its one point is results/<study>).
RARE = P.points[0] if P.sweep is None else None
RARE_LEVELS = RARE.cfg.rare_event.max_levels if RARE is not None and RARE.cfg.rare_event is not None else 0
RARE_MC = ([f for f in (f"{OUT}/sigma_{s}/chunk_{c}.nc" for s in RARE.sigmas for c in RARE.chunks) if os.path.exists(f)]
           if RARE is not None else [])


rule rare:
    input:
        f"{OUT}/products/rare_events.nc",
        f"{OUT}/figures/rare_events.png",


rule rare_level:
    input:
        config=P.stage(OUT, "rare") if RARE is not None else [],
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
    resources:
        mem_mb=P.chunk_mem_mb(OUT) if RARE is not None else 1000,
        runtime=lambda w, threads: P.rare_level_runtime_min(threads),
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS={threads} hotspots rare-level {input.config} --sigma-index {wildcards.s} "
        "--level {wildcards.l} --threads {threads} {params.previous} -o {output} 2> {log}"


rule rare_product:
    input:
        config=P.stage(OUT, "rare") if RARE is not None else [],
        levels=expand(f"{OUT}/rare/sigma_{{s}}/level_{RARE_LEVELS - 1}.nc", s=RARE.sigmas if RARE is not None else []),
    output:
        f"{OUT}/products/rare_events.nc",
    log:
        f"{OUT}/logs/rare_product.log",
    resources:
        mem_mb=P.products_resources(OUT)[0],
        runtime=P.small_job_minutes(),
    conda:
        ENV
    shell:
        "hotspots rare-product {input.config} -o {output} {input.levels} 2> {log}"


rule rare_figure:
    input:
        config=P.stage(OUT, "rare") if RARE is not None else [],
        product=f"{OUT}/products/rare_events.nc",
    output:
        f"{OUT}/figures/rare_events.png",
    params:
        mc=" ".join(RARE_MC),  # plain Monte Carlo chunk files, where they exist (not required)
    log:
        f"{OUT}/logs/rare_figure.log",
    resources:
        mem_mb=P.products_resources(OUT)[0],
        runtime=P.small_job_minutes(),
    conda:
        ENV
    shell:
        "hotspots rare-figure {input.config} --product {input.product} -o {output} --mc {params.mc} 2> {log}"
