// Layout probe: the 1080p bench's reconstruction traffic under three basis
// layouts, outside the renderer (docs/performance.md, "1080p on another
// host"). Evidence for a pack-format change, not part of the build:
//   gcc -O2 -mavx2 scripts/layout-probe.c -o /tmp/layout-probe && /tmp/layout-probe
// Reconstruction traffic of the 1080p bench under three basis layouts.
// 8 models (common sizes 240x160 .. 480x320, Y + U + V parts), K = 20, i16;
// 50 instances, scale s in [0.3, 1]: each output row needs source rows
// floor(y/s) and +1 of each part (bilinear), each reconstructed once, whole
// width. acc = mean + sum_k w_k b_k via AVX2 madd on component pairs.
//  A component-major (the pack today): comp k's element e at k*V + e
//  B pair-interleaved: pair j, element e -> (b_2j[e], b_2j+1[e]) adjacent
//  C row-blocked: per part row r, the K components' segments of that row adjacent
#include <stdio.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>
#include <time.h>
#include <immintrin.h>
#define K 20
static double now(){struct timespec t;clock_gettime(CLOCK_MONOTONIC,&t);return t.tv_sec+t.tv_nsec*1e-9;}
typedef struct { int w[3], h[3], start[3]; long V; int16_t *A, *B, *C, *mean; } Model;
static int32_t out[4096];
static long bytes;
static void row_A(Model*m,int p,int r,const int16_t*wt){
  int W=m->w[p]; long e0=m->start[p]+(long)r*W;
  for(int c=0;c<W;c+=8){ __m256i acc=_mm256_setzero_si256();
    for(int j=0;j<K/2;j++){ __m128i a=_mm_loadu_si128((__m128i*)(m->A+(2*j)*m->V+e0+c)); __m128i b=_mm_loadu_si128((__m128i*)(m->A+(2*j+1)*m->V+e0+c));
      __m256i ab=_mm256_set_m128i(_mm_unpackhi_epi16(a,b),_mm_unpacklo_epi16(a,b));
      acc=_mm256_add_epi32(acc,_mm256_madd_epi16(ab,_mm256_set1_epi32(((uint16_t)wt[2*j])|((int32_t)wt[2*j+1]<<16))));}
    __m256i mv=_mm256_cvtepi16_epi32(_mm_loadu_si128((__m128i*)(m->mean+e0+c)));
    _mm256_storeu_si256((__m256i*)(out+c),_mm256_add_epi32(mv,_mm256_srai_epi32(acc,15)));}
  bytes+=(long)W*2*(K+1);
}
static void row_B(Model*m,int p,int r,const int16_t*wt){
  int W=m->w[p]; long e0=m->start[p]+(long)r*W;
  for(int c=0;c<W;c+=8){ __m256i acc=_mm256_setzero_si256();
    for(int j=0;j<K/2;j++){ __m256i ab=_mm256_loadu_si256((__m256i*)(m->B+(long)j*2*m->V+2*(e0+c)));
      acc=_mm256_add_epi32(acc,_mm256_madd_epi16(ab,_mm256_set1_epi32(((uint16_t)wt[2*j])|((int32_t)wt[2*j+1]<<16))));}
    __m256i mv=_mm256_cvtepi16_epi32(_mm_loadu_si128((__m128i*)(m->mean+e0+c)));
    _mm256_storeu_si256((__m256i*)(out+c),_mm256_add_epi32(mv,_mm256_srai_epi32(acc,15)));}
  bytes+=(long)W*2*(K+1);
}
static void row_C(Model*m,int p,int r,const int16_t*wt){
  int W=m->w[p]; long e0=m->start[p]+(long)r*W; int16_t*base=m->C+(long)K*m->start[p]+(long)r*K*W;
  for(int c=0;c<W;c+=8){ __m256i acc=_mm256_setzero_si256();
    for(int j=0;j<K/2;j++){ __m128i a=_mm_loadu_si128((__m128i*)(base+(2*j)*W+c)); __m128i b=_mm_loadu_si128((__m128i*)(base+(2*j+1)*W+c));
      __m256i ab=_mm256_set_m128i(_mm_unpackhi_epi16(a,b),_mm_unpacklo_epi16(a,b));
      acc=_mm256_add_epi32(acc,_mm256_madd_epi16(ab,_mm256_set1_epi32(((uint16_t)wt[2*j])|((int32_t)wt[2*j+1]<<16))));}
    __m256i mv=_mm256_cvtepi16_epi32(_mm_loadu_si128((__m128i*)(m->mean+e0+c)));
    _mm256_storeu_si256((__m256i*)(out+c),_mm256_add_epi32(mv,_mm256_srai_epi32(acc,15)));}
  bytes+=(long)W*2*(K+1);
}
int main(){
  Model ms[8]; int sw[8]={240,270,300,330,360,400,440,480};
  for(int i=0;i<8;i++){Model*m=&ms[i]; int W=sw[i],H=W*2/3; m->w[0]=W;m->h[0]=H;m->w[1]=m->w[2]=W/2;m->h[1]=m->h[2]=H/2;
    m->start[0]=0;m->start[1]=W*H;m->start[2]=W*H+(W/2)*(H/2); m->V=(long)W*H+2L*(W/2)*(H/2)+64;
    m->A=aligned_alloc(64,((m->V*K*2+63)/64)*64+64); m->B=aligned_alloc(64,((m->V*K*2+63)/64)*64+64); m->C=aligned_alloc(64,((m->V*K*2+63)/64)*64+64); m->mean=aligned_alloc(64,((m->V*2+63)/64)*64+64);
    for(long e=0;e<m->V*K;e++){m->A[e]=m->B[e]=m->C[e]=(int16_t)(e*7);} for(long e=0;e<m->V;e++)m->mean[e]=1;}
  srand(1); double sc[50]; int mod[50]; int16_t wt[50][K];
  for(int n=0;n<50;n++){sc[n]=0.3+0.7*(rand()/(double)RAND_MAX); mod[n]=n%8; for(int k=0;k<K;k++)wt[n][k]=rand()%2000-1000;}
  void (*fs[3])(Model*,int,int,const int16_t*)={row_A,row_B,row_C}; const char*nm[3]={"A component-major","B pair-interleaved","C row-blocked"};
  double t[3][15];
  for(int rep=0;rep<15;rep++) for(int L=0;L<3;L++){ bytes=0; double t0=now();
    for(int n=0;n<50;n++){Model*m=&ms[mod[n]]; for(int p=0;p<3;p++){ int H=m->h[p]; int oh=(int)(H*sc[n]); int last=-1;
      for(int y=0;y<oh;y++){int r0=(int)(y/sc[n]); for(int r=r0;r<=r0+1&&r<H;r++) if(r>last){fs[L](m,p,r,wt[n]); last=r;}}}}
    t[L][rep]=now()-t0; if(rep==0&&L==0) printf("bytes per frame %.1f MB\n",bytes/1e6);}
  for(int L=0;L<3;L++){ double v[15]; memcpy(v,t[L],sizeof v); for(int i=0;i<15;i++)for(int j=i+1;j<15;j++)if(v[j]<v[i]){double x=v[i];v[i]=v[j];v[j]=x;}
    printf("%-20s median %.2f ms (%.1f GB/s), min %.2f\n",nm[L],v[7]*1e3,bytes/v[7]/1e9,v[0]*1e3);}
  printf("%d\n",out[5]);
}
