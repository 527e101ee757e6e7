! A Fortran program using the installed supervox in situ (use supervox_insitu): a lattice of
! 6 x 6 x 6 hexahedra numbered from 1, the field x + 2y + 3z, one step rendered by the control
! file given (argument 1) and written as a .vtu (argument 2) for `supervox render` to compare.
program insitu_box
  use mpi
  use supervox_insitu
  use, intrinsic :: iso_c_binding
  implicit none
  integer, parameter :: n = 6, np1 = n + 1
  real(c_double), allocatable, target :: xyz(:, :), f(:)
  integer(c_int64_t), allocatable, target :: offsets(:), conn(:)
  integer(c_int8_t), allocatable, target :: types(:)
  integer :: ierr, i, j, k, c, m, st
  integer, parameter :: di(0:7) = [0, 1, 1, 0, 0, 1, 1, 0], dj(0:7) = [0, 0, 1, 1, 0, 0, 1, 1]
  integer, parameter :: dk(0:7) = [0, 0, 0, 0, 1, 1, 1, 1]
  character(len=1024) :: control, vtu
  type(c_ptr) :: vis
  call MPI_Init(ierr)
  call get_command_argument(1, control)
  call get_command_argument(2, vtu)
  allocate (xyz(3, np1**3), f(np1**3), offsets(n**3 + 1), conn(8 * n**3), types(n**3))
  do k = 0, n
    do j = 0, n
      do i = 0, n
        xyz(:, id(i, j, k)) = [i, j, k] / dble(n)
        f(id(i, j, k)) = (i + 2 * j + 3 * k) / dble(n)
      end do
    end do
  end do
  c = 0
  offsets(1) = 1
  do k = 0, n - 1
    do j = 0, n - 1
      do i = 0, n - 1
        c = c + 1
        types(c) = int(SV_HEXAHEDRON, c_int8_t)
        do m = 0, 7
          conn(8 * (c - 1) + m + 1) = id(i + di(m), j + dj(m), k + dk(m))
        end do
        offsets(c + 1) = 8 * c + 1
      end do
    end do
  end do
  st = sv_insitu_init(MPI_COMM_WORLD, control, vis)
  if (st == SV_OK) st = sv_insitu_mesh(vis, xyz, offsets, conn, types)
  if (st == SV_OK) st = sv_insitu_field(vis, "f", f, 1, SV_POINT_DATA)
  if (st == SV_OK) st = sv_insitu_execute(vis, 7, 0.5d0)
  if (st == SV_OK) st = sv_insitu_write(vis, vtu)
  if (st /= SV_OK) then
    write (0, '(a)') "insitu_box: " // sv_last_error_message()
  else
    ! an error comes back as a status and a message, not an abort
    st = sv_insitu_field(vis, "g", f, 0, SV_POINT_DATA)
    write (*, '(a, i0, a)') "bad field: status ", st, ": " // sv_last_error_message()
    st = sv_insitu_field(vis, "g", f(1:size(f):2), 1, SV_POINT_DATA)  ! a section: its copy would be gone
    write (*, '(a, i0, a)') "section: status ", st, ": " // sv_last_error_message()
    st = sv_insitu_mesh(vis, xyz, offsets(1:n**3), conn, types)       ! one offset short
    write (*, '(a, i0, a)') "short offsets: status ", st, ": " // sv_last_error_message()
    st = sv_insitu_execute(vis, 8, 0.6d0)                               ! the failures above, on every rank
    write (*, '(a, i0, a)') "execute after them: status ", st, ": " // sv_last_error_message()
    st = SV_OK
  end if
  call sv_insitu_finalize(vis)
  call MPI_Finalize(ierr)
  if (st /= SV_OK) stop 1
contains
  integer(c_int64_t) function id(i, j, k)
    integer, intent(in) :: i, j, k
    id = 1 + i + np1 * (j + np1 * k)
  end function id
end program insitu_box
