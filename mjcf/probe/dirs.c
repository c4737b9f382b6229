#include "common.h"
int main(){load("mjcf/pick_place.xml");set_from_key("neutral");
 const char*nm[3]={"forearm_roll","wrist_rotate","waist"};
 for(int k=0;k<3;k++){set_from_key("neutral");double y0[3];int j=jid(nm[k]);double*xm=D->site_xmat+9*EE;double a0=atan2(xm[3*1+1],xm[3*0+1]);
  D->qpos[M->jnt_qposadr[j]]+=0.3;mj_forward(M,D);double a1=atan2(xm[3*1+1],xm[3*0+1]);
  printf("%s +0.3: finger-opening axis (ee y) yaw seen from above %.3f -> %.3f rad; ee pos %.3f %.3f %.3f; ee x-axis %.2f %.2f %.2f\n",nm[k],a0,a1,D->site_xpos[3*EE],D->site_xpos[3*EE+1],D->site_xpos[3*EE+2],xm[0],xm[3],xm[6]);}
 // single DLS step per action from measured q
 double lams[3]={0.02,0.05,0.1};
 for(int li=0;li<3;li++){LAMBDA=lams[li];const double*lo=numeric("workspace_low"),*hi=numeric("workspace_high");double R[9];topdown(0,R);double worst=0;int worstt=0;
 M->opt.disableflags|=mjDSBL_CONTACT;
 for(int i=0;i<2;i++)for(int jj=0;jj<2;jj++)for(int kk=0;kk<2;kk++){double p[3]={i?hi[0]:lo[0],jj?hi[1]:lo[1],kk?hi[2]:lo[2]};set_from_key("neutral");int reach=-1;
  for(int t=0;t<72;t++){double qm[6],q[6];for(int c=0;c<6;c++)qm[c]=D->qpos[ARM_Q[c]];ik(p,R,qm,q,1);mju_copy(QDES,q,6);act(0.037);if(reach<0&&dist3(p,D->site_xpos+3*EE)<0.005)reach=t;}
  double e=dist3(p,D->site_xpos+3*EE);if(e>worst)worst=e;if(reach>worstt||reach<0)worstt=reach<0?999:reach;}
 printf("one DLS step/action from measured q, lambda %.2f: corners of box from neutral: max err after 3 s %.2f mm, slowest to reach 5 mm: %d actions\n",LAMBDA,worst*1000,worstt);}
}
