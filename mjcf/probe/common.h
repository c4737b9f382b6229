// shared probe helpers: load, DLS IK, stepping with gravity compensation, OSMesa render -> PNG
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <mujoco/mujoco.h>
#include <GL/osmesa.h>
#include <png.h>
static void err_(const char*m){fprintf(stderr,"MJ ERROR: %s\n",m);exit(1);}
static void warn_(const char*m){fprintf(stderr,"MJ WARNING: %s\n",m);}
static mjModel*M; static mjData*D; static mjData*S; // S = scratch for IK
static int ARM_Q[6], ARM_V[6], EE, LF, RF, ACT_GRIP;
static double LAMBDA=0.05; static int SUBSTEPS=8;
static const char*ARMJ[6]={"waist","shoulder","elbow","forearm_roll","wrist_angle","wrist_rotate"};
static int jid(const char*n){int i=mj_name2id(M,mjOBJ_JOINT,n); if(i<0){fprintf(stderr,"no joint %s\n",n);exit(1);} return i;}
static int sid(const char*n){int i=mj_name2id(M,mjOBJ_SITE,n); if(i<0){fprintf(stderr,"no site %s\n",n);exit(1);} return i;}
static int bid(const char*n){int i=mj_name2id(M,mjOBJ_BODY,n); if(i<0){fprintf(stderr,"no body %s\n",n);exit(1);} return i;}
static const double* numeric(const char*n){int i=mj_name2id(M,mjOBJ_NUMERIC,n); if(i<0){fprintf(stderr,"no numeric %s\n",n);exit(1);} return M->numeric_data+M->numeric_adr[i];}
static void load(const char*f){mju_user_error=err_;mju_user_warning=warn_;char e[1000];M=mj_loadXML(f,0,e,1000);if(!M){printf("load fail %s\n",e);exit(1);}
 D=mj_makeData(M);S=mj_makeData(M);
 for(int i=0;i<6;i++){int j=jid(ARMJ[i]);ARM_Q[i]=M->jnt_qposadr[j];ARM_V[i]=M->jnt_dofadr[j];}
 EE=sid("ee");LF=M->jnt_qposadr[jid("left_finger")];RF=M->jnt_qposadr[jid("right_finger")];ACT_GRIP=mj_name2id(M,mjOBJ_ACTUATOR,"gripper");}
// top-down rotation with finger-opening direction at yaw psi from +y
static void topdown(double psi,double R[9]){ // columns x,y,z of ee frame, row-major R[3*r+c]
 double x[3]={0,0,-1},y[3]={-sin(psi),cos(psi),0},z[3]={cos(psi),sin(psi),0};
 for(int r=0;r<3;r++){R[3*r]=x[r];R[3*r+1]=y[r];R[3*r+2]=z[r];}}
// orientation error: 0.5 * sum_i cur_i x tgt_i
static void roterr(const double*cur,const double*tgt,double e[3]){e[0]=e[1]=e[2]=0;
 for(int c=0;c<3;c++){double a[3]={cur[c],cur[3+c],cur[6+c]},b[3]={tgt[c],tgt[3+c],tgt[6+c]},x[3];mju_cross(x,a,b);for(int k=0;k<3;k++)e[k]+=0.5*x[k];}}
// solve IK on scratch data from q0 (6), write q (6); returns final pos error (m); wrot weights orientation
static double ik(const double*p,const double*R,const double*q0,double*q,int iters){
 mju_copy(S->qpos,D->qpos,M->nq); for(int i=0;i<6;i++)S->qpos[ARM_Q[i]]=q0[i];
 double jp[3*64],jr[3*64],J[36],e[6],perr=1;
 for(int it=0;it<iters;it++){mj_kinematics(M,S);mj_comPos(M,S);
  double*xp=S->site_xpos+3*EE,*xm=S->site_xmat+9*EE;
  for(int k=0;k<3;k++)e[k]=p[k]-xp[k]; roterr(xm,R,e+3); perr=sqrt(e[0]*e[0]+e[1]*e[1]+e[2]*e[2]);
  mj_jacSite(M,S,jp,jr,EE);
  for(int r=0;r<3;r++)for(int c=0;c<6;c++){J[6*r+c]=jp[M->nv*r+ARM_V[c]];J[6*(r+3)+c]=jr[M->nv*r+ARM_V[c]];}
  // dq = J^T (J J^T + l^2 I)^-1 e
  double A[36],y[6],dq[6]; for(int r=0;r<6;r++)for(int c=0;c<6;c++){double s=0;for(int k=0;k<6;k++)s+=J[6*r+k]*J[6*c+k];A[6*r+c]=s+(r==c?LAMBDA*LAMBDA:0);}
  mju_cholFactor(A,6,0);mju_cholSolve(y,A,e,6);
  for(int c=0;c<6;c++){dq[c]=0;for(int r=0;r<6;r++)dq[c]+=J[6*r+c]*y[r];}
  for(int c=0;c<6;c++){int j=M->dof_jntid[ARM_V[c]];double v=S->qpos[ARM_Q[c]]+dq[c];
   double lo=M->jnt_range[2*j],hi=M->jnt_range[2*j+1];S->qpos[ARM_Q[c]]=v<lo?lo:v>hi?hi:v;}
 }
 mj_kinematics(M,S);{double*xp=S->site_xpos+3*EE;perr=0;for(int k=0;k<3;k++)perr+=(p[k]-xp[k])*(p[k]-xp[k]);perr=sqrt(perr);}
 for(int i=0;i<6;i++)q[i]=S->qpos[ARM_Q[i]]; return perr;}
static double QDES[6];
// one 24 Hz action: set arm ctrl to QDES, gripper ctrl g, SUBSTEPS physics steps with gravcomp
static void act(double g){for(int i=0;i<6;i++)D->ctrl[i]=QDES[i];D->ctrl[ACT_GRIP]=g;
 for(int s=0;s<SUBSTEPS;s++){for(int i=0;i<M->nv;i++)D->qfrc_applied[i]=0;for(int i=0;i<6;i++)D->qfrc_applied[ARM_V[i]]=D->qfrc_bias[ARM_V[i]];mj_step(M,D);}}
// move ee target towards p (max speed vmax m/action), orientation R, for n actions
static double TGT[3];
static void moveto(const double*p,const double*R,double g,int n,double vmax){
 for(int t=0;t<n;t++){double d[3],nd=0;for(int k=0;k<3;k++){d[k]=p[k]-TGT[k];nd+=d[k]*d[k];}nd=sqrt(nd);
  double s=nd>vmax?vmax/nd:1;for(int k=0;k<3;k++)TGT[k]+=s*d[k];
  double q[6];ik(TGT,R,QDES,q,30);mju_copy(QDES,q,6);act(g);}}
static void set_from_key(const char*k){int i=mj_name2id(M,mjOBJ_KEY,k);mj_resetDataKeyframe(M,D,i);mj_forward(M,D);
 for(int j=0;j<6;j++)QDES[j]=D->qpos[ARM_Q[j]];mju_copy3(TGT,D->site_xpos+3*EE);}
static double dist3(const double*a,const double*b){double s=0;for(int k=0;k<3;k++)s+=(a[k]-b[k])*(a[k]-b[k]);return sqrt(s);}
// ---------- rendering
static OSMesaContext GLC; static unsigned char*GLBUF; static mjvScene SCN; static mjrContext CON; static mjvOption OPT; static int GLINIT=0;
static void gl_init(void){int at[]={OSMESA_FORMAT,OSMESA_RGBA,OSMESA_DEPTH_BITS,24,OSMESA_STENCIL_BITS,8,OSMESA_PROFILE,OSMESA_COMPAT_PROFILE,OSMESA_CONTEXT_MAJOR_VERSION,1,OSMESA_CONTEXT_MINOR_VERSION,5,0};
 GLC=OSMesaCreateContextAttribs(at,NULL);if(!GLC){printf("osmesa fail\n");exit(1);}GLBUF=malloc(1024*1024*4);
 if(!OSMesaMakeCurrent(GLC,GLBUF,GL_UNSIGNED_BYTE,1024,1024)){printf("makecurrent fail\n");exit(1);}
 mjv_defaultScene(&SCN);mjv_makeScene(M,&SCN,2000);mjr_defaultContext(&CON);mjr_makeContext(M,&CON,mjFONTSCALE_100);mjr_setBuffer(mjFB_OFFSCREEN,&CON);mjv_defaultOption(&OPT);GLINIT=1;}
static void render_png(const char*cam,int w,int h,const char*fn){if(!GLINIT)gl_init();
 mjvCamera c;mjv_defaultCamera(&c);c.type=mjCAMERA_FIXED;c.fixedcamid=mj_name2id(M,mjOBJ_CAMERA,cam);
 mjrRect vp={0,0,w,h};mjv_updateScene(M,D,&OPT,NULL,&c,mjCAT_ALL,&SCN);mjr_render(vp,&SCN,&CON);
 unsigned char*rgb=malloc(w*h*3);mjr_readPixels(rgb,NULL,vp,&CON);
 FILE*f=fopen(fn,"wb");png_structp p=png_create_write_struct(PNG_LIBPNG_VER_STRING,0,0,0);png_infop in=png_create_info_struct(p);
 png_init_io(p,f);png_set_IHDR(p,in,w,h,8,PNG_COLOR_TYPE_RGB,PNG_INTERLACE_NONE,PNG_COMPRESSION_TYPE_DEFAULT,PNG_FILTER_TYPE_DEFAULT);png_write_info(p,in);
 for(int r=h-1;r>=0;r--)png_write_row(p,rgb+r*w*3);png_write_end(p,0);png_destroy_write_struct(&p,&in);fclose(f);free(rgb);}
