/* The Floquet kernel compiled for AVX2 (4 lanes per vector); setup.py adds
 * -mavx2 and floquet_kernel.py loads it where the processor has AVX2.  Same
 * operations, same bits as the portable build (see _floquet_kernel.c). */
#include "_floquet_kernel.c"
