// Are the two vCPUs independent cores? Time one copy, then two at once, of an ALU
// loop (mode 0) and of an L2-resident streaming sum (mode 1). Two copies as fast as
// one: no shared physical core. PERFORMANCE.md, goal 3.
//   gcc -O2 -o two_cores two_cores.c && for m in 0 1; do ./two_cores $m; ./two_cores $m & ./two_cores $m; wait; done
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
int main(int argc,char**argv){int mode=atoi(argv[1]);struct timespec a,b;clock_gettime(CLOCK_MONOTONIC,&a);
double s=0;
if(mode==0){double x=1.0001,y=0.9999;for(long i=0;i<400000000;i++){x=x*y+1e-9;y=y*x-1e-9;} s=x+y;}
else {long n=1<<16; double*v=malloc(n*8*4);for(long i=0;i<4*n;i++)v[i]=i; for(int r=0;r<6000;r++)for(long i=0;i<4*n;i++)s+=v[i]*1.0000001;}
clock_gettime(CLOCK_MONOTONIC,&b);printf("%d %.3f s (%g)\n",mode,(b.tv_sec-a.tv_sec)+1e-9*(b.tv_nsec-a.tv_nsec),s);}
