# vtk.smk -- ParaView time series (.vtp + .pvd) and off-screen pictures of an impact run.


rule vtk:
    input:
        run=rules.impact.output.run,
    output:
        # the collections ParaView opens (the per-frame .vtp files they list are beside them)
        **vtk_outputs(),
    log:
        "results/{run}/vtk.log",
    conda:
        "../envs/vtk.yaml"
    params:
        run_dir=input_dir,
        out=output_dir,
        crown_width=crown_width,
    shell:
        "postproc vtk {params.run_dir:q} --out {params.out:q} --crown-width-rm {params.crown_width:q} > {log:q} 2>&1"


# snapshots before the impact, at the kinetic-energy peak of crown 1 (found in one
# particle-only pass over the frames) and at the end
rule render:
    input:
        run=rules.impact.output.run,
    output:
        report(
            directory("results/{run}/render"),
            patterns=["{name}.png"],
            caption="../report/render.rst",
            category="Pictures",
            subcategory="{run}",
        ),
    log:
        "results/{run}/render.log",
    conda:
        "../envs/vtk.yaml"
    params:
        run_dir=input_dir,
        crown_width=crown_width,
    shell:
        "postproc render {params.run_dir:q} --out {output:q} --crown-width-rm {params.crown_width:q} > {log:q} 2>&1"
