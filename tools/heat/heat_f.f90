! heat_f: the heat example in Fortran 2008, rendering while it runs through `use supervox_insitu`.
!
!   mpirun -np 2 build/tools/heat/heat_f --cells 100000 --steps 50 --control vis.json -o out
!
! The unit box as a lattice of n^3 cells, hexahedra except the columns x < 1/3, each split into two
! wedges (a hybrid mesh); z slabs of cells over the ranks with one layer of overlap (flagged
! ghost), nodes numbered from 1 as Fortran counts. The temperature T lives at the nodes and
! diffuses by finite volumes on the nodes' dual boxes (insulated walls: half boxes, no flux out),
! explicit Euler at 0.9 of the stability bound, from the same two warm blobs as the C example.
program heat_f
  use mpi
  use supervox_insitu
  use, intrinsic :: iso_c_binding
  implicit none
  integer :: ierr, rank, nranks, n, steps, vtu_every, step, st, k0, k1, kc0, kc1, np1, nlayers
  integer :: i, j, k, c, executed, failures, written, nargs, a, ok
  integer(c_int64_t) :: ncells, npoints, nconn, p
  integer(8) :: cells
  logical :: json, trace, have_control
  character(len=4096) :: control, outdir, arg, path
  real(c_double), allocatable, target :: xyz(:, :), T(:), Tn(:)
  integer(c_int64_t), allocatable, target :: offsets(:), conn(:), gids(:)
  integer(c_int8_t), allocatable, target :: types(:), ghosts(:)
  type(c_ptr) :: vis
  type(sv_insitu_stats) :: s
  double precision :: h, dt, kappa, t0, solve, insitu, lap, cx, wall
  integer :: nb(3, 2)

  call MPI_Init(ierr)
  call MPI_Comm_rank(MPI_COMM_WORLD, rank, ierr)
  call MPI_Comm_size(MPI_COMM_WORLD, nranks, ierr)
  cells = 100000
  steps = 20
  vtu_every = 0
  kappa = 1.0d0
  json = .false.
  trace = .false.
  have_control = .false.
  outdir = "."
  nargs = command_argument_count()
  a = 1
  do while (a <= nargs)
    call get_command_argument(a, arg)
    select case (trim(arg))
    case ("--json")
      json = .true.
    case ("--trace")  ! each execute's stages on stderr
      trace = .true.
    case ("--cells", "--steps", "--vtu-every", "--control", "-o", "--kappa")
      if (a == nargs) call usage("an option without its value")
      call get_command_argument(a + 1, path)
      select case (trim(arg))
      case ("--cells")
        read (path, *, iostat=st) cells
      case ("--steps")
        read (path, *, iostat=st) steps
      case ("--vtu-every")
        read (path, *, iostat=st) vtu_every
      case ("--kappa")
        read (path, *, iostat=st) kappa
      case ("--control")
        control = path
        have_control = .true.
        st = 0
      case ("-o")
        outdir = path
        st = 0
      end select
      if (st /= 0) call usage("a number expected")
      a = a + 1
    case default
      call usage("unknown option " // trim(arg))
    end select
    a = a + 1
  end do
  ! n^3 lattice cells, a third of them two wedges: about 4/3 n^3 cells
  n = max(2 * nranks, nint((0.75d0 * dble(cells))**(1.0d0 / 3.0d0)))
  if (cells < 10 .or. cells > 2000000000_8 .or. steps < 0 .or. vtu_every < 0 .or. kappa <= 0) &
    call usage("--cells in 10..2e9, --steps and --vtu-every >= 0, --kappa > 0")
  h = 1.0d0 / n
  np1 = n + 1
  k0 = rank * n / nranks            ! this rank's cell layers k0 .. k1-1
  k1 = (rank + 1) * n / nranks
  kc0 = max(k0 - 1, 0)              ! and the overlap's
  kc1 = min(k1 + 1, n)
  nlayers = kc1 - kc0 + 1           ! point layers kc0 .. kc1

  npoints = int(np1, c_int64_t) * np1 * nlayers
  allocate (xyz(3, npoints), T(npoints), Tn(npoints), gids(npoints))
  do k = kc0, kc1
    do j = 0, n
      do i = 0, n
        p = local(i, j, k)
        xyz(:, p) = [i * h, j * h, k * h]
        gids(p) = i + int(np1, c_int64_t) * (j + int(np1, c_int64_t) * k)
        T(p) = blobs(xyz(:, p))
      end do
    end do
  end do
  ncells = 0
  do k = kc0, kc1 - 1
    do j = 0, n - 1
      do i = 0, n - 1
        ncells = ncells + merge(2, 1, 3 * i < n)
      end do
    end do
  end do
  allocate (offsets(ncells + 1), types(ncells), ghosts(ncells), conn(8 * ncells))
  c = 0
  nconn = 0
  offsets(1) = 1
  do k = kc0, kc1 - 1
    do j = 0, n - 1
      do i = 0, n - 1
        if (3 * i < n) then  ! the bottom quad split along 0-2, VTK's wedge order (triangle 0,1,2 facing out)
          call put(SV_WEDGE, [corner(0), corner(2), corner(1), corner(4), corner(6), corner(5)])
          call put(SV_WEDGE, [corner(0), corner(3), corner(2), corner(4), corner(7), corner(6)])
        else
          call put(SV_HEXAHEDRON, [(corner(a), a = 0, 7)])
        end if
      end do
    end do
  end do

  vis = c_null_ptr
  if (have_control) then
    st = sv_insitu_init(MPI_COMM_WORLD, control, vis, outdir)  ! collective: the same answer on every rank
    if (st /= SV_OK .and. rank == 0) write (0, '(a)') "heat_f: in situ: " // sv_last_error_message() // &
      " (running without it)"
    if (st == SV_OK) then
      st = sv_insitu_mesh(vis, xyz, offsets, conn, types, ghosts, gids)
      if (st /= SV_OK) write (0, '(a, i0, a)') "heat_f: rank ", rank, ": in situ: " // sv_last_error_message() // &
        " (running without it)"
      ok = merge(1, 0, st == SV_OK)  ! every rank goes on with in situ, or none does: its executes are collective
      call MPI_Allreduce(MPI_IN_PLACE, ok, 1, MPI_INTEGER, MPI_MIN, MPI_COMM_WORLD, ierr)
      if (ok == 0) call sv_insitu_finalize(vis)
    end if
  end if

  dt = 0.9d0 * h * h / (6.0d0 * kappa)  ! every eigenvalue of the update is below 12 kappa / h^2
  solve = 0
  insitu = 0
  executed = 0
  failures = 0
  written = 0
  wall = MPI_Wtime()
  do step = 0, steps
    if (step > 0) then
      t0 = MPI_Wtime()
      call advance()
      solve = solve + (MPI_Wtime() - t0)
    end if
    if (c_associated(vis)) then
      st = sv_insitu_field(vis, "T", T, 1, SV_POINT_DATA)  ! a failure here comes back from the execute
      st = sv_insitu_execute(vis, step, step * dt)
      call sv_insitu_last(vis, s)
      if (st /= SV_OK) then
        failures = failures + 1
        if (rank == 0) write (0, '(a)') "heat_f: " // sv_last_error_message()  ! it names the step
      else if (s%datasets > 0) then
        executed = executed + 1
        insitu = insitu + s%total
        if (trace .and. rank == 0) write (0, '(a, i0, a, 6(f8.4, a))') "heat_f: step ", step, ": in situ ", s%total, &
          " s: volume ", s%volume, " (gather ", s%gather, "), cast ", s%cast, ", composite ", s%composite, ", write ", &
          s%write, ""
      end if
      if (vtu_every > 0) then
        if (mod(step, vtu_every) == 0) then
          write (path, '(a, "/heat_f_t", i4.4, ".pvtu")') trim(outdir), step
          st = sv_insitu_write(vis, path)
          if (st == SV_OK) written = written + 1
          if (st /= SV_OK .and. rank == 0) write (0, '(a)') "heat_f: " // sv_last_error_message()
        end if
      end if
    end if
  end do
  wall = MPI_Wtime() - wall
  call MPI_Allreduce(MPI_IN_PLACE, solve, 1, MPI_DOUBLE_PRECISION, MPI_MAX, MPI_COMM_WORLD, ierr)
  call MPI_Allreduce(MPI_IN_PLACE, insitu, 1, MPI_DOUBLE_PRECISION, MPI_MAX, MPI_COMM_WORLD, ierr)
  cells = 0
  do c = 1, int(ncells)
    if (ghosts(c) == 0) cells = cells + 1
  end do
  call MPI_Allreduce(MPI_IN_PLACE, cells, 1, MPI_INTEGER8, MPI_SUM, MPI_COMM_WORLD, ierr)
  if (rank == 0) then
    if (json) then
      write (*, '(a, i0, a, i0, a, i0, a, es12.5, a, es12.5, a, i0, a, es12.5, a, i0, a, i0, a, es12.5, a)') &
        '{"ranks": ', nranks, ', "cells": ', cells, ', "steps": ', steps, ', "dt": ', dt, ', "solver_step": ', &
        solve / max(steps, 1), ', "insitu_executes": ', executed, ', "insitu_step": ', insitu / max(executed, 1), &
        ', "insitu_failures": ', failures, ', "vtu_written": ', written, ', "wall": ', wall, '}'
    else
      write (*, '(a, i0, a, i0, a, i0, a, f8.4, a, i0, a, f8.4, a)') "heat_f: ", cells, " cells on ", nranks, &
        " rank(s), ", steps, " steps: solver ", solve / max(steps, 1), " s a step; in situ ", executed, &
        " time(s), ", insitu / max(executed, 1), " s each"
    end if
  end if
  call sv_insitu_finalize(vis)
  call MPI_Finalize(ierr)
  if (failures > 0) stop 3

contains

  subroutine usage(why)
    character(len=*), intent(in) :: why
    if (rank == 0) write (0, '(a)') "heat_f: " // why // new_line('a') // &
      "usage: heat_f [--cells N] [--steps S] [--control CONTROL.json] [-o DIR] [--vtu-every N] [--kappa K] [--json] " // &
      "[--trace]"
    call MPI_Finalize(ierr)
    stop 2
  end subroutine usage

  ! The local number (from 1) of lattice point (i, j, k).
  integer(c_int64_t) function local(i, j, k)
    integer, intent(in) :: i, j, k
    local = 1 + i + int(np1, c_int64_t) * (j + int(np1, c_int64_t) * (k - kc0))
  end function local

  ! Corner m (VTK's hexahedron order) of lattice cell (i, j, k), numbered from 1.
  integer(c_int64_t) function corner(m)
    integer, intent(in) :: m
    integer, parameter :: di(0:7) = [0, 1, 1, 0, 0, 1, 1, 0], dj(0:7) = [0, 0, 1, 1, 0, 0, 1, 1]
    integer, parameter :: dk(0:7) = [0, 0, 0, 0, 1, 1, 1, 1]
    corner = local(i + di(m), j + dj(m), k + dk(m))
  end function corner

  subroutine put(type, nodes)
    integer, intent(in) :: type
    integer(c_int64_t), intent(in) :: nodes(:)
    c = c + 1
    types(c) = int(type, c_int8_t)
    ghosts(c) = int(merge(SV_GHOST_DUPLICATE_CELL, 0, k < k0 .or. k >= k1), c_int8_t)
    conn(nconn + 1:nconn + size(nodes)) = nodes
    nconn = nconn + size(nodes)
    offsets(c + 1) = nconn + 1
  end subroutine put

  double precision function blobs(x)
    real(c_double), intent(in) :: x(3)
    double precision :: d1, d2
    d1 = sum((x - 0.5d0 - [-0.15d0, 0.0d0, 0.1d0])**2)
    d2 = sum((x - 0.5d0 - [0.2d0, 0.1d0, -0.15d0])**2)
    blobs = exp(-d1 / (2 * 0.1d0**2)) + 0.6d0 * exp(-d2 / (2 * 0.08d0**2))
  end function blobs

  ! One explicit step on the point layers this rank owns (k0 .. k1), then the overlap's layers from
  ! the neighbours.
  subroutine advance()
    integer :: ii, jj, kk, ax, up, down, plane
    integer :: idx(3), lim
    double precision :: w
    do kk = k0, k1
      do jj = 0, n
        do ii = 0, n
          idx = [ii, jj, kk]
          lap = 0
          do ax = 1, 3
            nb(:, 1) = idx
            nb(:, 2) = idx
            nb(ax, 1) = idx(ax) - 1
            nb(ax, 2) = idx(ax) + 1
            lim = n
            w = 1.0d0
            if (idx(ax) == 0 .or. idx(ax) == lim) w = 2.0d0  ! a half box: its one neighbour counts twice
            if (idx(ax) > 0) lap = lap + w * (T(local(nb(1, 1), nb(2, 1), nb(3, 1))) - T(local(ii, jj, kk)))
            if (idx(ax) < lim) lap = lap + w * (T(local(nb(1, 2), nb(2, 2), nb(3, 2))) - T(local(ii, jj, kk)))
          end do
          Tn(local(ii, jj, kk)) = T(local(ii, jj, kk)) + dt * kappa * lap / (h * h)
        end do
      end do
    end do
    do kk = k0, k1
      T(local(0, 0, kk):local(n, n, kk)) = Tn(local(0, 0, kk):local(n, n, kk))
    end do
    plane = np1 * np1
    down = merge(rank - 1, MPI_PROC_NULL, rank > 0)
    up = merge(rank + 1, MPI_PROC_NULL, rank < nranks - 1)
    if (k0 > 0) then ! my layer k0+1 down, its layer k0-1 in
      call MPI_Sendrecv(T(local(0, 0, k0 + 1)), plane, MPI_DOUBLE_PRECISION, down, 1, &
                        T(local(0, 0, k0 - 1)), plane, MPI_DOUBLE_PRECISION, down, 2, MPI_COMM_WORLD, &
                        MPI_STATUS_IGNORE, ierr)
    end if
    if (k1 < n) then ! my layer k1-1 up, its layer k1+1 in
      call MPI_Sendrecv(T(local(0, 0, k1 - 1)), plane, MPI_DOUBLE_PRECISION, up, 2, &
                        T(local(0, 0, k1 + 1)), plane, MPI_DOUBLE_PRECISION, up, 1, MPI_COMM_WORLD, &
                        MPI_STATUS_IGNORE, ierr)
    end if
  end subroutine advance
end program heat_f
