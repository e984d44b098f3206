/* A stand-in for Windows' bcryptprimitives.dll, for wine only: Rust's standard library on
   Windows imports ProcessPrng from bcryptprimitives.dll (present since Windows 8, in every
   Windows 10/11), and Debian 12's wine 8.0 has no such DLL, so the FMU's DLL would not load
   under it. tests/python/test_fmu_platforms.py builds this as bcryptprimitives.dll beside
   the test executable (the loader looks in the executable's directory first); it fills the
   buffer with RtlGenRandom (advapi32's SystemFunction036), which wine has. It is never
   shipped: on real Windows the system's DLL is used. */
#include <windows.h>

BOOLEAN WINAPI SystemFunction036(PVOID buffer, ULONG length);

__declspec(dllexport) BOOL WINAPI ProcessPrng(PBYTE data, SIZE_T length) {
    while (length > 0) {
        ULONG chunk = length > 0x40000000 ? 0x40000000 : (ULONG)length;
        if (!SystemFunction036(data, chunk)) return FALSE;
        data += chunk;
        length -= chunk;
    }
    return TRUE;
}
