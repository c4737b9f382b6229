#include "common.h"
static int BQ,TQ,TGQ,OBQ; static int HOOK,TPUSH,TGS;
static void setfree(int adr,const double*p){double*q=D->qpos+adr;q[0]=p[0];q[1]=p[1];q[2]=p[2];q[3]=1;q[4]=q[5]=q[6]=0;}
static void setup(double qb,double qt,int blocked2){set_from_key("neutral");D->qpos[BQ]=qb;D->qpos[TQ]=qt;
 const double*off=numeric("target_object_in_drawer");double p[3]={0.33+off[0],0.15-qb+off[1],off[2]};setfree(TGQ,p);
 if(blocked2)setfree(OBQ,numeric("obstruction_blocking"));mj_forward(M,D);}
static void hold(int n,double g){for(int t=0;t<n;t++){act(g);}}
int main(int argc,char**argv){load("mjcf/drawer.xml");
 BQ=M->jnt_qposadr[jid("bottom_drawer_slide")];TQ=M->jnt_qposadr[jid("top_drawer_slide")];TGQ=M->jnt_qposadr[jid("target_object_free")];OBQ=M->jnt_qposadr[jid("obstruction_free")];
 HOOK=sid("bottom_handle_hook");TPUSH=sid("top_drawer_push");TGS=sid("target_object");
 const char*mode=argc>1?argv[1]:"all";
 if(!strcmp(mode,"render")){const char*nm[4]={"closed","open","blocked1","blocked2"};double qb[4]={0,0.1,0,0},qt[4]={0,0,0.1,0};
  for(int i=0;i<4;i++){setup(qb[i],qt[i],i==3);char f[64];sprintf(f,"dr_%s_48.png",nm[i]);render_png("agent",48,48,f);sprintf(f,"dr_%s_256.png",nm[i]);render_png("agent",256,256,f);}
  return 0;}
 // (a) rest, each initial condition
 {const char*nm[4]={"closed","open","blocked1","blocked2"};double qb[4]={0,0.1,0,0},qt[4]={0,0,0.1,0};
  for(int i=0;i<4;i++){setup(qb[i],qt[i],i==3);double p0[4][3];const char*on[4]={"target_object","obstruction","distractor_0","distractor_1"};
   for(int k=0;k<4;k++)mju_copy3(p0[k],D->site_xpos+3*sid(on[k]));double b0=D->qpos[BQ],t0=D->qpos[TQ];hold(120,0.037);
   printf("(a) %-8s 5 s rest: moved target %.1e obstr %.1e d0 %.1e d1 %.1e m; drawers dq %.1e %.1e\n",nm[i],dist3(p0[0],D->site_xpos+3*sid(on[0])),dist3(p0[1],D->site_xpos+3*sid(on[1])),dist3(p0[2],D->site_xpos+3*sid(on[2])),dist3(p0[3],D->site_xpos+3*sid(on[3])),D->qpos[BQ]-b0,D->qpos[TQ]-t0);}}
 double R[9];topdown(M_PI/2,R);double G0=numeric("gripper_closed")[0],GO=numeric("gripper_open")[0];
 // (e1) hook + pull + push, N trials with jitter
 int N=argc>2?atoi(argv[2]):10;int nopen=0,nclose=0;srand(2);
 for(int tr=0;tr<N;tr++){setup(0,0,0);double jx=(rand()/(double)RAND_MAX-0.5)*0.04,jz=(rand()/(double)RAND_MAX)*0.01;
  double h[3];mju_copy3(h,D->site_xpos+3*HOOK);double p[3]={h[0]+jx,h[1],0.10};hold(3,G0);moveto(p,R,G0,30,0.02);p[2]=0.03+jz;moveto(p,R,G0,20,0.01);
  double pull=0.11;p[1]-=pull;double fmax=0;for(int t=0;t<40;t++){moveto(p,R,G0,1,0.01);}
  hold(10,G0);double qo=D->qpos[BQ];
  p[1]+=pull+0.01;for(int t=0;t<40;t++)moveto(p,R,G0,1,0.01);hold(10,G0);double qc=D->qpos[BQ];
  nopen+=qo>0.095;nclose+=qc<0.005;printf("  hook trial %d (dx %.3f z %.3f): pulled q=%.4f (%.0f%%), pushed back q=%.4f\n",tr,jx,p[2],qo,qo/0.1*100,qc);}
 printf("(e) bottom drawer: opened >95%% %d/%d, closed <5%% %d/%d\n",nopen,N,nclose,N);
 // (e2) top drawer open: try to hook bottom handle
 {setup(0,0.1,0);double h[3];mju_copy3(h,D->site_xpos+3*HOOK);double p[3]={h[0],h[1],0.20};hold(3,G0);moveto(p,R,G0,30,0.02);p[2]=0.03;moveto(p,R,G0,40,0.01);
  double ez=D->site_xpos[3*EE+2],tz=fmin(D->site_xpos[3*LF/1*0+3*sid("left_fingertip")+2],D->site_xpos[3*sid("right_fingertip")+2]);
  p[1]-=0.11;for(int t=0;t<40;t++)moveto(p,R,G0,1,0.01);hold(10,G0);
  printf("(e) top drawer open (q=%.3f): descending onto the hook point stopped at ee z %.3f (fingertips %.3f; handle bar z 0.030..0.042, top-drawer floor underside 0.079); after 'pulling' bottom q=%.4f, top q=%.4f\n",D->qpos[TQ],ez,tz,D->qpos[BQ],D->qpos[TQ]);}
 // (e3) push top drawer closed
 {int ok=0;for(int tr=0;tr<N;tr++){setup(0,0.1,0);double jx=(rand()/(double)RAND_MAX-0.5)*0.06;double s[3];mju_copy3(s,D->site_xpos+3*TPUSH);double p[3]={s[0]+jx,s[1]-0.03,0.20};hold(3,G0);moveto(p,R,G0,30,0.02);p[2]=s[2]+0.0;moveto(p,R,G0,20,0.01);
  p[1]=0.15-0.005-0.011+0.005;for(int t=0;t<40;t++)moveto(p,R,G0,1,0.01);hold(10,G0);ok+=D->qpos[TQ]<0.005;printf("  push top trial %d: top q=%.4f\n",tr,D->qpos[TQ]);}
  printf("(e) pushing the top drawer closed: %d/%d end < 5%% open\n",ok,N);}
 // blocked 2: obstruction in front, try pull
 {int blocked=0,solved=0;for(int tr=0;tr<N;tr++){setup(0,0,1);double jx=(rand()/(double)RAND_MAX-0.5)*0.03;double h[3];mju_copy3(h,D->site_xpos+3*HOOK);double p[3]={h[0]+jx,h[1],0.12};hold(3,G0);moveto(p,R,G0,30,0.02);p[2]=0.03;moveto(p,R,G0,20,0.01);
  p[1]-=0.11;for(int t=0;t<40;t++)moveto(p,R,G0,1,0.01);hold(10,G0);double qb=D->qpos[BQ];blocked+=qb<0.095;
  // now solve it: push drawer back, grasp the obstruction, move it aside, open the drawer
  p[1]+=0.12;moveto(p,R,G0,40,0.01);p[2]=0.15;moveto(p,R,G0,20,0.02);double*o=D->site_xpos+3*sid("obstruction");double Ro[9];topdown(0,Ro);
  double q1[3]={o[0],o[1],0.15};moveto(q1,Ro,GO,30,0.02);q1[2]=0.06;moveto(q1,Ro,GO,20,0.01);moveto(q1,Ro,G0,12,0.01);q1[2]=0.16;moveto(q1,Ro,G0,20,0.01);double oz=o[2];
  double q2[3]={0.20,0.0,0.16};moveto(q2,Ro,G0,40,0.01);q2[2]=0.055;moveto(q2,Ro,G0,20,0.01);moveto(q2,Ro,GO,12,0.01);q2[2]=0.16;moveto(q2,Ro,GO,15,0.02);
  mju_copy3(h,D->site_xpos+3*HOOK);double p2[3]={h[0],h[1],0.12};moveto(p2,R,G0,30,0.02);p2[2]=0.03;moveto(p2,R,G0,20,0.01);p2[1]-=0.11;for(int t=0;t<40;t++)moveto(p2,R,G0,1,0.01);hold(10,G0);
  int ok=D->qpos[BQ]>0.095;solved+=ok;printf("  blocked2 trial %d: first pull q=%.4f; bottle lifted to z %.3f, set down at %.3f %.3f %.3f; then pull q=%.4f\n",tr,qb,oz,o[0],o[1],o[2],D->qpos[BQ]);}
  printf("(e) blocked 2: pulling with the bottle in front leaves the drawer < 95%% open %d/%d; after grasping the bottle away, the pull opens it > 95%% %d/%d\n",blocked,N,solved,N);}
 // (f) grasp target from open drawer
 {int ok=0;for(int tr=0;tr<N;tr++){setup(0.1,0,0);hold(5,GO);double*o=D->site_xpos+3*TGS;double p[3]={o[0],o[1],0.12};
  double Rr[9];double yaw=M_PI/2+(rand()/(double)RAND_MAX-0.5)*0.3;topdown(yaw,Rr);
  moveto(p,Rr,GO,30,0.02);p[2]=o[2]+0.0025;moveto(p,Rr,GO,20,0.01);moveto(p,Rr,G0,12,0.01);p[2]=0.16;moveto(p,Rr,G0,30,0.02);hold(24,G0);
  int s=o[2]>numeric("drawer_success")[0]&&dist3(o,D->site_xpos+3*EE)<numeric("drawer_success")[1];ok+=s;
  printf("  drawer grasp trial %d: object z %.3f dist to ee %.3f bottom q %.4f success %d\n",tr,o[2],dist3(o,D->site_xpos+3*EE),D->qpos[BQ],s);}
  printf("(f) target lifted out of the open drawer: %d/%d\n",ok,N);}
}
