#!/usr/bin/python3
"""The in situ examples as a user runs them: heat (C, finite elements) and heat_f (Fortran,
finite volumes) under mpirun at 1, 2 and 3 ranks render every 5 steps through a control file
(a shaded volume, a slice drawn in it, an EXR, a .vdb). Each picture equals (largest channel
difference at most 1/255) `supervox render` of the same step written as .pvtu, with the same
options: the post hoc path. The pictures of every rank count agree too. A control file naming a
field the solver never gives fails each execute with a message naming it, and the solver still
runs to its end; a control file supervox refuses leaves the solver running without pictures.

usage: test_insitu.py SUPERVOX HEAT HEAT_F MPIEXEC WORKDIR
"""
import json
import os
import shutil
import sys

from cli_util import check, compare, failures, finish, run

DATASET = {'field': 'T', 'resolution': 40, 'every': 5}
IMAGES = [
    {'output': 'T.png', 'size': [96, 80], 'colormap': 'inferno', 'opacity': '0:0,0.15:0.05,1:0.9', 'range': [0, 1],
     'shade': True},
    {'output': 'T_slice.png', 'size': [96, 80], 'range': [0, 1], 'opacity': '0:0,1:0.4', 'azimuth': 60,
     'slice': 'plane:0.5,0.5,0.5,0,0.2,1', 'surface_opacity': 0.7},
    {'output': 'T.exr', 'size': [64, 48], 'range': [0, 1], 'elevation': 60},
]


def options(image):
    """The image's keys as `supervox render` options."""
    args = []
    for k, v in image.items():
        if k == 'output':
            continue
        flag = '--' + k.replace('_', '-')
        if v is True:
            args.append(flag)
        elif isinstance(v, list):
            args += [flag, ('x' if k == 'size' else ',').join(str(x) for x in v)]
        else:
            args += [flag, str(v)]
    return args


def mpi_env():
    e = dict(os.environ)
    e.update({'OMPI_ALLOW_RUN_AS_ROOT': '1', 'OMPI_ALLOW_RUN_AS_ROOT_CONFIRM': '1', 'OMP_NUM_THREADS': '1'})
    return e


def main():
    sv, heat, heat_f, mpiexec, work = sys.argv[1:6]
    work = os.path.abspath(work)
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    mpirun = [mpiexec, '--oversubscribe', '--bind-to', 'none', '-np']
    control = os.path.join(work, 'vis.json')
    with open(control, 'w') as f:
        json.dump({'datasets': [dict(DATASET, images=IMAGES)]}, f)
    examples = [('heat', heat, 'heat')] + ([('heat_f', heat_f, 'heat_f')] if heat_f != 'none' else [])
    if heat_f == 'none':
        print('heat_f left out: supervox was built without a Fortran compiler')
    for name, exe, stem in examples:
        pictures = {}
        for ranks in (1, 2, 3):
            out = os.path.join(work, '%s_np%d' % (name, ranks))
            os.makedirs(out)
            r = run(*mpirun, ranks, exe, '--cells', 20000, '--steps', 10, '--control', control, '-o', out,
                    '--vtu-every', 5, '--json', env=mpi_env())
            check(r.returncode == 0, '%s at %d ranks: %d %s' % (name, ranks, r.returncode, r.stderr[-2000:]))
            if r.returncode != 0:
                continue
            summary = json.loads(r.stdout.strip().splitlines()[-1])
            check(summary['insitu_executes'] == 3 and summary['vtu_written'] == 3 and summary['insitu_failures'] == 0,
                  '%s at %d ranks: %s' % (name, ranks, summary))
            for step in (5, 10):
                for image in IMAGES:
                    stem_out, ext = os.path.splitext(image['output'])
                    insitu = os.path.join(out, '%s_t%04d%s' % (stem_out, step, ext))
                    post = os.path.join(out, 'post_%s_t%04d%s' % (stem_out, step, ext))
                    p = run(sv, 'render', os.path.join(out, '%s_t%04d.pvtu' % (stem, step)), *options(image),
                            '--field', DATASET['field'], '--resolution', DATASET['resolution'], '--no-store', '-o', post)
                    check(p.returncode == 0, 'post hoc render: %s' % p.stderr)
                    d = compare(sv, insitu, post)['max'] if p.returncode == 0 else 1
                    print('%s np%d step %d %s: in situ against post hoc, max difference %g' % (name, ranks, step,
                                                                                              image['output'], d))
                    check(d <= 1 / 255 + 1e-6, '%s at %d ranks, step %d, %s: in situ differs from post hoc by %g' %
                          (name, ranks, step, image['output'], d))
                    pictures.setdefault((step, image['output']), []).append(insitu)
            vdb = os.path.join(out, 'T_t0010.vdb')
            check(not os.path.exists(vdb), 'no .vdb asked for, one written')
        for key, files in pictures.items():
            for other in files[1:]:
                d = compare(sv, files[0], other)['max']
                check(d <= 1 / 255 + 1e-6, '%s %s: %s against %s, max difference %g' % (name, key, files[0], other, d))
        first, last = pictures.get((5, 'T.png'), [None])[0], pictures.get((10, 'T.png'), [None])[0]
        if first and last:  # the heat moved between the steps: the pictures show it
            check(compare(sv, first, last)['max'] > 2 / 255, '%s: steps 5 and 10 drew the same picture' % name)

    # a .vdb of the step's volume, gathered over the ranks
    vdb_control = os.path.join(work, 'vdb.json')
    with open(vdb_control, 'w') as f:
        json.dump({'datasets': [dict(DATASET, every=10, images=[{'output': 'T.vdb'}])]}, f)
    out = os.path.join(work, 'vdb')
    os.makedirs(out)
    r = run(*mpirun, 2, heat, '--cells', 20000, '--steps', 10, '--control', vdb_control, '-o', out, env=mpi_env())
    check(r.returncode == 0, 'heat writing .vdb: %s' % r.stderr)
    info = run(sv, 'info', os.path.join(out, 'T_t0010.vdb'))
    check(info.returncode == 0 and 'T' in info.stdout, 'the .vdb is no grid of T: %s %s' % (info.stdout, info.stderr))

    # a field the solver never gives: every execute fails, said, the solver goes on to its end
    bad_field = os.path.join(work, 'bad_field.json')
    with open(bad_field, 'w') as f:
        json.dump({'datasets': [{'field': 'U', 'every': 2, 'images': [{'output': 'U.png'}]}]}, f)
    out = os.path.join(work, 'bad_field')
    os.makedirs(out)
    for name, exe, _ in examples:
        r = run(*mpirun, 2, exe, '--cells', 5000, '--steps', 4, '--control', bad_field, '-o', out, env=mpi_env())
        check(r.returncode == 3, '%s: a failing in situ should exit 3 after the run, not %d' % (name, r.returncode))
        check(r.stderr.count("'U'") >= 3 or r.stderr.count('U:') >= 3 or r.stderr.count(' U') >= 3,
              '%s: each of the 3 executes says the field: %s' % (name, r.stderr[-1500:]))
        check('4 steps' in r.stdout, '%s: the solver did not run to its end: %s' % (name, r.stdout))
    # a control file supervox refuses: said once, the solver runs without pictures
    refused = os.path.join(work, 'refused.json')
    with open(refused, 'w') as f:
        f.write('{"datasets": [{"field": "T", "images": [{"output": "a.png", "orbit": "z"}]}]}')
    r = run(*mpirun, 2, heat, '--cells', 5000, '--steps', 2, '--control', refused, '-o', out, env=mpi_env())
    check(r.returncode == 0 and 'orbit' in r.stderr and 'running without it' in r.stderr,
          'a refused control file: %d %s' % (r.returncode, r.stderr))
    finish()


if __name__ == '__main__':
    main()
