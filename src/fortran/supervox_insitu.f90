! supervox in situ from Fortran 2008: `use supervox_insitu` over the C API (supervox/insitu.h).
!
!   use supervox_insitu
!   type(c_ptr) :: vis
!   ierr = sv_insitu_init(MPI_COMM_WORLD, "vis.json", vis)            ! collective
!   ierr = sv_insitu_mesh(vis, xyz, offsets, conn, types, ghosts, gids) ! this rank's part, numbered from 1
!   do step = 1, nsteps
!     ...
!     ierr = sv_insitu_field(vis, "T", temperature, 1, SV_POINT_DATA)
!     ierr = sv_insitu_execute(vis, step, time)                          ! collective
!     if (ierr /= SV_OK) print *, trim(sv_last_error_message())         ! the solver goes on
!   end do
!   call sv_insitu_finalize(vis)
!
! Every function returns supervox's status (SV_OK = 0). The arrays are used where they lie: give
! whole contiguous arrays with the TARGET attribute (or ALLOCATABLE ones with TARGET), never
! sections or expressions, whose temporary copies are gone when the call returns (a section that
! is not contiguous is refused). The mesh's arrays stay alive and unchanged until the mesh is
! given again or finalize; a field's until the next step's first field (or finalize). comm is an integer handle (the mpi
! module's; with mpi_f08 pass comm%MPI_VAL). Node numbers run from 1 as Fortran counts (copied
! once to supervox's numbering from 0); pass base = 0 for arrays already numbered from 0 (no copy).
module supervox_insitu
  use, intrinsic :: iso_c_binding
  implicit none
  private

  integer, parameter, public :: SV_OK = 0
  integer, parameter, public :: SV_POINT_DATA = 0, SV_CELL_DATA = 1
  integer, parameter, public :: SV_TETRA = 10, SV_HEXAHEDRON = 12, SV_WEDGE = 13, SV_PYRAMID = 14
  integer, parameter, public :: SV_GHOST_DUPLICATE_CELL = 1

  ! What the last execute did (sv_insitu_stats), seconds on this rank.
  type, bind(c), public :: sv_insitu_stats
    integer(c_int) :: datasets, images, remapped
    real(c_double) :: volume, gather, surfaces, cast, composite, write, total
    integer(c_size_t) :: bytes
  end type sv_insitu_stats

  public :: sv_insitu_init, sv_insitu_mesh, sv_insitu_field, sv_insitu_execute, sv_insitu_write

  ! values(ncomp * n) or values(ncomp, n)
  interface sv_insitu_field
    module procedure field_1, field_2
  end interface sv_insitu_field
  public :: sv_insitu_last, sv_insitu_finalize, sv_last_error_message

  interface
    function c_init(comm, control, output_dir, ctx) bind(c, name="sv_insitu_init_fortran") result(st)
      import :: c_int, c_char, c_ptr
      integer(c_int), value :: comm
      character(kind=c_char), intent(in) :: control(*)
      type(c_ptr), value :: output_dir
      type(c_ptr), intent(out) :: ctx
      integer(c_int) :: st
    end function c_init
    function c_mesh(ctx, dim, npoints, points, noffsets, offsets, nconn, conn, ncells, types, nghosts, ghosts, &
                    nids, gids, base, not_contiguous) bind(c, name="sv_insitu_mesh_fortran") result(st)
      import :: c_int, c_int64_t, c_ptr
      type(c_ptr), value :: ctx, points, offsets, conn, types, ghosts, gids
      integer(c_int64_t), value :: dim, npoints, noffsets, nconn, ncells, nghosts, nids
      integer(c_int), value :: base, not_contiguous
      integer(c_int) :: st
    end function c_mesh
    function c_field(ctx, name, nvalues, values, ncomp, assoc, not_contiguous) bind(c, name="sv_insitu_field_fortran") &
        result(st)
      import :: c_int, c_int64_t, c_char, c_ptr
      type(c_ptr), value :: ctx, values
      character(kind=c_char), intent(in) :: name(*)
      integer(c_int64_t), value :: nvalues
      integer(c_int), value :: ncomp, assoc, not_contiguous
      integer(c_int) :: st
    end function c_field
    function c_execute(ctx, step, time) bind(c, name="sv_insitu_execute") result(st)
      import :: c_int, c_int64_t, c_double, c_ptr
      type(c_ptr), value :: ctx
      integer(c_int64_t), value :: step
      real(c_double), value :: time
      integer(c_int) :: st
    end function c_execute
    function c_write(ctx, path) bind(c, name="sv_insitu_write") result(st)
      import :: c_int, c_char, c_ptr
      type(c_ptr), value :: ctx
      character(kind=c_char), intent(in) :: path(*)
      integer(c_int) :: st
    end function c_write
    subroutine c_last(ctx, stats) bind(c, name="sv_insitu_last")
      import :: c_ptr, sv_insitu_stats
      type(c_ptr), value :: ctx
      type(sv_insitu_stats), intent(out) :: stats
    end subroutine c_last
    subroutine c_finalize(ctx) bind(c, name="sv_insitu_finalize")
      import :: c_ptr
      type(c_ptr), intent(inout) :: ctx
    end subroutine c_finalize
    function c_last_error() bind(c, name="sv_last_error") result(p)
      import :: c_ptr
      type(c_ptr) :: p
    end function c_last_error
    function c_strlen(s) bind(c, name="strlen") result(n)
      import :: c_ptr, c_size_t
      type(c_ptr), value :: s
      integer(c_size_t) :: n
    end function c_strlen
  end interface

contains

  ! Collective over comm: reads the control file; outputs relative to output_dir when given.
  integer function sv_insitu_init(comm, control, ctx, output_dir) result(st)
    integer, intent(in) :: comm
    character(len=*), intent(in) :: control
    type(c_ptr), intent(out) :: ctx
    character(len=*), intent(in), optional :: output_dir
    character(kind=c_char, len=:), allocatable, target :: dir
    if (present(output_dir)) then
      dir = trim(output_dir) // c_null_char
      st = c_init(int(comm, c_int), trim(control) // c_null_char, c_loc(dir), ctx)
    else
      st = c_init(int(comm, c_int), trim(control) // c_null_char, c_null_ptr, ctx)
    end if
  end function sv_insitu_init

  ! This rank's mesh: points(3, npoints); cell c's nodes connectivity(offsets(c) .. offsets(c+1) - 1)
  ! (offsets has ncells + 1 entries, from base); types(ncells) VTK cell types; ghosts(ncells)
  ! vtkGhostType bytes (SV_GHOST_DUPLICATE_CELL for overlap cells); global_ids(npoints). Whole
  ! contiguous arrays (variables with TARGET, not sections or expressions: supervox keeps their
  ! addresses); the sizes are checked against each other.
  integer function sv_insitu_mesh(ctx, points, offsets, connectivity, types, ghosts, global_ids, base) result(st)
    type(c_ptr), intent(in) :: ctx
    real(c_double), intent(in), target :: points(:, :)
    integer(c_int64_t), intent(in), target :: offsets(:), connectivity(:)
    integer(c_int8_t), intent(in), target :: types(:)
    integer(c_int8_t), intent(in), target, optional :: ghosts(:)
    integer(c_int64_t), intent(in), target, optional :: global_ids(:)
    integer, intent(in), optional :: base
    type(c_ptr) :: g, ids
    integer(c_int) :: b, bad
    integer(c_int64_t) :: ng, ni
    b = 1
    if (present(base)) b = int(base, c_int)
    g = c_null_ptr
    ids = c_null_ptr
    ng = 0
    ni = 0
    bad = 0
    if (.not. is_contiguous(points)) bad = ior(bad, 1)
    if (.not. is_contiguous(offsets)) bad = ior(bad, 2)
    if (.not. is_contiguous(connectivity)) bad = ior(bad, 4)
    if (.not. is_contiguous(types)) bad = ior(bad, 8)
    if (present(ghosts)) then
      if (.not. is_contiguous(ghosts)) bad = ior(bad, 16)
      g = c_loc(ghosts)
      ng = size(ghosts, kind=c_int64_t)
    end if
    if (present(global_ids)) then
      if (.not. is_contiguous(global_ids)) bad = ior(bad, 32)
      ids = c_loc(global_ids)
      ni = size(global_ids, kind=c_int64_t)
    end if
    st = c_mesh(ctx, size(points, 1, kind=c_int64_t), size(points, 2, kind=c_int64_t), c_loc(points), &
                size(offsets, kind=c_int64_t), c_loc(offsets), size(connectivity, kind=c_int64_t), c_loc(connectivity), &
                size(types, kind=c_int64_t), c_loc(types), ng, g, ni, ids, b, bad)
  end function sv_insitu_mesh

  ! A field's values this step: values(ncomp * n), or values(ncomp, n), n the points or cells (assoc);
  ! a whole contiguous array with TARGET, alive until the next step's first field.
  integer function field_1(ctx, name, values, ncomp, assoc) result(st)
    type(c_ptr), intent(in) :: ctx
    character(len=*), intent(in) :: name
    real(c_double), intent(in), target :: values(:)
    integer, intent(in) :: ncomp, assoc
    st = c_field(ctx, trim(name) // c_null_char, size(values, kind=c_int64_t), c_loc(values), int(ncomp, c_int), &
                 int(assoc, c_int), merge(0_c_int, 1_c_int, is_contiguous(values)))
  end function field_1

  integer function field_2(ctx, name, values, ncomp, assoc) result(st)
    type(c_ptr), intent(in) :: ctx
    character(len=*), intent(in) :: name
    real(c_double), intent(in), target :: values(:, :)
    integer, intent(in) :: ncomp, assoc
    if (size(values, 1) /= ncomp) then  ! refused by the size check: ncomp values a tuple, tuples along the 2nd
      st = c_field(ctx, trim(name) // c_null_char, -1_c_int64_t, c_loc(values), int(ncomp, c_int), int(assoc, c_int), 0)
    else
      st = c_field(ctx, trim(name) // c_null_char, size(values, kind=c_int64_t), c_loc(values), int(ncomp, c_int), &
                   int(assoc, c_int), merge(0_c_int, 1_c_int, is_contiguous(values)))
    end if
  end function field_2

  ! Collective: the control file's outputs due at this step.
  integer function sv_insitu_execute(ctx, step, time) result(st)
    type(c_ptr), intent(in) :: ctx
    integer, intent(in) :: step
    double precision, intent(in) :: time
    st = c_execute(ctx, int(step, c_int64_t), real(time, c_double))
  end function sv_insitu_execute

  ! Collective: the mesh and fields as path (.pvtu: one piece a rank; .vtu alone).
  integer function sv_insitu_write(ctx, path) result(st)
    type(c_ptr), intent(in) :: ctx
    character(len=*), intent(in) :: path
    st = c_write(ctx, trim(path) // c_null_char)
  end function sv_insitu_write

  subroutine sv_insitu_last(ctx, stats)
    type(c_ptr), intent(in) :: ctx
    type(sv_insitu_stats), intent(out) :: stats
    call c_last(ctx, stats)
  end subroutine sv_insitu_last

  ! Collective: frees everything; ctx becomes c_null_ptr.
  subroutine sv_insitu_finalize(ctx)
    type(c_ptr), intent(inout) :: ctx
    call c_finalize(ctx)
  end subroutine sv_insitu_finalize

  ! The message of the last failure on this thread.
  function sv_last_error_message() result(msg)
    character(len=:), allocatable :: msg
    type(c_ptr) :: p
    character(kind=c_char), pointer :: chars(:)
    integer :: i, n
    p = c_last_error()
    n = int(c_strlen(p))
    call c_f_pointer(p, chars, [n])
    allocate(character(len=n) :: msg)
    do i = 1, n
      msg(i:i) = chars(i)
    end do
  end function sv_last_error_message
end module supervox_insitu
