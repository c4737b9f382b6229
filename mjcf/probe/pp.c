#include "common.h"
static int OBJQ; static int OBJB,OSITE;
static void place_obj(double x,double y,double yaw){double*q=D->qpos+OBJQ;q[0]=x;q[1]=y;q[2]=0.0175;q[3]=cos(yaw/2);q[4]=0;q[5]=0;q[6]=sin(yaw/2);mj_forward(M,D);}
int main(int argc,char**argv){load("mjcf/pick_place.xml");OBJQ=M->jnt_qposadr[jid("object_free")];OBJB=bid("object");OSITE=sid("object");
 const char*mode=argc>1?argv[1]:"all";
 // (a) rest 5 s
 set_from_key("neutral");double p0[3];mju_copy3(p0,D->site_xpos+3*OSITE);double ee0[3];mju_copy3(ee0,D->site_xpos+3*EE);
 for(int t=0;t<120;t++)act(0.037);
 printf("(a) 5 s at rest: object moved %.2e m, ee drift %.2e m, ncon %d\n",dist3(p0,D->site_xpos+3*OSITE),dist3(ee0,D->site_xpos+3*EE),D->ncon);
 {set_from_key("neutral");int t=0;while(D->qpos[LF]>0.0152&&t<100){act(0);t++;}int tc=t;t=0;while(D->qpos[LF]<0.0365&&t<100){act(0.037);t++;}
  printf("gripper (empty): closes to 0.0152 in %d actions (%.2f s), opens to 0.0365 in %d actions\n",tc,tc/24.,t);
  set_from_key("neutral");}
 if(!strcmp(mode,"render")){set_from_key("neutral");render_png("agent",48,48,"pp_48.png");render_png("agent",256,256,"pp_256.png");render_png("agent",1024,1024,"pp_1024.png");return 0;}
 // (b) IK grid over workspace box, physical tracking
 const double*lo=numeric("workspace_low"),*hi=numeric("workspace_high");double R[9];topdown(0,R);
M->opt.disableflags|=mjDSBL_CONTACT; double worst=0,worstk=0,sum=0,worsto=0;int n=0;
 for(int i=0;i<3;i++)for(int j=0;j<3;j++)for(int k=0;k<3;k++){double p[3]={lo[0]+(hi[0]-lo[0])*i/2.,lo[1]+(hi[1]-lo[1])*j/2.,lo[2]+(hi[2]-lo[2])*k/2.};
  set_from_key("neutral");for(int t=0;t<60;t++){double q[6];double ek=ik(p,R,QDES,q,50);mju_copy(QDES,q,6);act(0.037);if(t==59&&ek>worstk)worstk=ek;}
  double e=dist3(p,D->site_xpos+3*EE);double oe[3];roterr(D->site_xmat+9*EE,R,oe);double oa=asin(fmin(1,sqrt(oe[0]*oe[0]+oe[1]*oe[1]+oe[2]*oe[2])))*180/M_PI;
  if(e>worst)worst=e;if(oa>worsto)worsto=oa;sum+=e;n++; if(e>0.003)printf("  pt %.2f %.2f %.2f err %.4f\n",p[0],p[1],p[2],e);}
 M->opt.disableflags&=~mjDSBL_CONTACT; printf("(b) 27 grid pts over box, after 2.5 s physical tracking: mean err %.2f mm, max %.2f mm, kinematic IK max %.2e m, max tilt %.2f deg\n",sum/n*1000,worst*1000,worstk,worsto);
 // (c)+(d) grasps
 const double*olo=numeric("object_on_table_low"),*ohi=numeric("object_on_table_high");srand(1);int ok=0,okc=0,okt=0,N=argc>2?atoi(argv[2]):20;double maxslip_all=0;
 for(int tr=0;tr<N;tr++){set_from_key("neutral");double x=olo[0]+(ohi[0]-olo[0])*rand()/(double)RAND_MAX,y=olo[1]+(ohi[1]-olo[1])*rand()/(double)RAND_MAX,yaw=(rand()/(double)RAND_MAX-0.5)*M_PI/2;
  place_obj(x,y,yaw);for(int t=0;t<5;t++)act(0.037);
  double Rg[9];topdown(yaw,Rg);double p[3]={x,y,0.10};moveto(p,Rg,0.037,30,0.02);p[2]=0.02;moveto(p,Rg,0.037,20,0.01);
  int tcl=0;for(;tcl<24;tcl++){double a=D->qpos[LF];moveto(p,Rg,0,1,0.01);if(tcl>1&&fabs(D->qpos[LF]-a)<2e-5)break;}if(tr<3)printf("  grasp closes on the cube in %d actions\n",tcl);moveto(p,Rg,0,4,0.01);
  double fl=D->qpos[LF],fr=D->qpos[RF];
  p[2]=0.15;moveto(p,Rg,0,20,0.02);double*o=D->site_xpos+3*OSITE;int lifted=o[2]>0.10&&dist3(o,D->site_xpos+3*EE)<0.03;
  // carry 3 s: to above tray and around
  double rel0[3],rw[3];for(int k=0;k<3;k++)rw[k]=o[k]-D->site_xpos[3*EE+k];mju_mulMatTVec(rel0,D->site_xmat+9*EE,rw,3,3);double maxslip=0;int held=1;
  const double*tc=D->site_xpos+3*sid("tray_center");double pt[3]={tc[0],tc[1],0.12};double Rt[9];topdown(0,Rt);
  for(int t=0;t<72;t++){double*dst=t<40?pt:(double[]){0.36,0.1,0.18};moveto(dst,t<40?Rt:Rg,0,1,0.02);double rel[3];for(int k=0;k<3;k++)rw[k]=o[k]-D->site_xpos[3*EE+k];mju_mulMatTVec(rel,D->site_xmat+9*EE,rw,3,3);double s=dist3(rel,rel0);if(s>maxslip)maxslip=s;if(o[2]<0.05)held=0;}
  moveto(pt,Rt,0,30,0.02);
  int carried=held&&lifted; if(carried&&maxslip>maxslip_all)maxslip_all=maxslip;
  // (d) drop
  moveto(pt,Rt,0.037,36,0.02);double dx=o[0]-tc[0],dy=o[1]-tc[1];int intray=fabs(dx)<0.06&&fabs(dy)<0.06&&o[2]<0.04;
  double r=sqrt(dx*dx+dy*dy);int succ=r<numeric("tray_success")[0]&&o[2]<numeric("tray_success")[1];
  ok+=lifted;okc+=carried;okt+=intray&&succ;
  printf("  trial %2d obj (%.3f %.3f yaw %5.1f) fingers closed %.4f %.4f lifted %d carried %d slip %.1f mm | drop: r %.3f z %.3f in tray %d success %d\n",tr,x,y,yaw*180/M_PI,fl,fr,lifted,carried,maxslip*1000,r,o[2],intray,succ);}
 printf("(c) lifted %d/%d, held through 3 s carry %d/%d (max slip among held %.1f mm)\n(d) dropped into tray and success %d/%d\n",ok,N,okc,N,maxslip_all*1000,okt,N);
}
