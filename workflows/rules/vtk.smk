# vtk.smk -- ParaView time series (.vtp + .pvd) and off-screen pictures of an impact run.


rule vtk:
    input:
        run="results/{run}/impact/run.json",
    output:
        directory("results/{run}/vtk"),
    log:
        "results/{run}/vtk.log",
    params:
        run_dir=input_dir,
        crown_width=crown_width,
    shell:
        "postproc vtk {params.run_dir} --out {output} --crown-width-rm {params.crown_width} -q > {log} 2>&1"


# snapshots before the impact, at the kinetic-energy peak of crown 1 (found in one
# particle-only pass over the frames) and at the end
rule render:
    input:
        run="results/{run}/impact/run.json",
    output:
        directory("results/{run}/render"),
    log:
        "results/{run}/render.log",
    params:
        run_dir=input_dir,
        crown_width=crown_width,
    shell:
        "postproc render {params.run_dir} --out {output} --crown-width-rm {params.crown_width} > {log} 2>&1"
