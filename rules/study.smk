# The study: warm-up, chunk jobs, per-sigma products, summary and figures, and a sweep's stacked summary
# and figures (included by the Snakefile, which makes P, OUT and ENV).


rule warmup:
    input:
        lambda w: P.stage(w.pdir, "chunk"),
    output:
        "{pdir}/.numba_warm",
    log:
        "{pdir}/logs/warmup.log",
    threads: 2
    resources:
        mem_mb=lambda w: P.chunk_mem_mb(w.pdir),
        runtime=15,
    conda:
        ENV
    shell:
        "hotspots warmup {input} --jobs {threads} -o {output} 2> {log}"


rule chunk:
    input:
        config=lambda w: P.stage(w.pdir, "chunk"),
        warm="{pdir}/.numba_warm",
    output:
        "{pdir}/sigma_{s}/chunk_{c}.nc",
    log:
        "{pdir}/logs/chunk_s{s}_c{c}.log",
    benchmark:
        "{pdir}/benchmarks/chunk_s{s}_c{c}.tsv"
    threads: 1
    resources:
        mem_mb=lambda w: P.chunk_mem_mb(w.pdir),
        runtime=lambda w: P.chunk_runtime_min(w.pdir),
    conda:
        ENV
    shell:
        "NUMBA_NUM_THREADS=1 hotspots run-chunk {input.config} --sigma-index {wildcards.s} --chunk {wildcards.c} "
        "-o {output} 2> {log}"


rule reduce:
    input:
        config=lambda w: P.stage(w.pdir, "reduce"),
        chunks=lambda w: P.chunk_files(w.pdir, w.s),
    output:
        "{pdir}/products/sigma_{s}.nc",
    log:
        "{pdir}/logs/reduce_s{s}.log",
    benchmark:
        "{pdir}/benchmarks/reduce_s{s}.tsv"
    resources:
        mem_mb=lambda w: P.reduce_resources(w.pdir)[0],
        runtime=lambda w: P.reduce_resources(w.pdir)[1],
    conda:
        ENV
    shell:
        "hotspots reduce {input.config} --sigma-index {wildcards.s} -o {output} {input.chunks} 2> {log}"


rule summarize:
    input:
        config=lambda w: P.stage(w.pdir, "summarize"),
        products=lambda w: P.product_files(w.pdir),
    output:
        "{pdir}/products/summary.nc",
    log:
        "{pdir}/logs/summarize.log",
    resources:
        mem_mb=lambda w: P.products_resources(w.pdir)[0],
        runtime=lambda w: P.products_resources(w.pdir)[1],
    conda:
        ENV
    shell:
        "hotspots summarize {input.config} -o {output} {input.products} 2> {log}"


rule figures:
    input:
        config=lambda w: P.stage(w.pdir, "figures"),
        summary="{pdir}/products/summary.nc",
        products=lambda w: P.product_files(w.pdir),
    output:
        [report(f"{{pdir}}/figures/{name}", category="Figures", caption=CAPTION) for name in P.figures],
    log:
        "{pdir}/logs/figures.log",
    params:
        out_dir=lambda w, output: os.path.dirname(output[0]),
    resources:
        mem_mb=lambda w: P.products_resources(w.pdir)[0],
        runtime=lambda w: P.products_resources(w.pdir)[1],
    conda:
        ENV
    shell:
        "hotspots figures {input.config} --out-dir {params.out_dir} --summary {input.summary} {input.products} 2> {log}"


if P.sweep is not None:

    rule summarize_sweep:
        input:
            config=P.stage(OUT, "summarize"),
            summaries=P.point_summaries(),
        output:
            f"{OUT}/products/summary.nc",
        log:
            f"{OUT}/logs/summarize_sweep.log",
        resources:
            mem_mb=P.products_resources(OUT)[0],
            runtime=P.products_resources(OUT)[1],
        conda:
            ENV
        shell:
            "hotspots summarize {input.config} -o {output} {input.summaries} 2> {log}"

    rule figures_sweep:
        input:
            config=P.stage(OUT, "figures"),
            summary=f"{OUT}/products/summary.nc",
            points=P.point_summaries(),
        output:
            [report(f"{OUT}/figures/{name}", category="Sweep", caption=CAPTION) for name in P.sweep_figures],
        log:
            f"{OUT}/logs/figures_sweep.log",
        params:
            out_dir=f"{OUT}/figures",
        resources:
            mem_mb=P.products_resources(OUT)[0],
            runtime=P.products_resources(OUT)[1],
        conda:
            ENV
        shell:
            "hotspots figures {input.config} --out-dir {params.out_dir} --summary {input.summary} {input.points} 2> {log}"
